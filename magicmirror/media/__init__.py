"""Image and video input: decoding user files into (h, w, 3) uint8 RGB arrays, with clear errors.

Exports decode_image, read_image, is_image (images.py); VideoInfo, open_video, iter_frames (video.py);
media_kind (kind.py); draw_faces (overlay.py).
"""

from magicmirror.media.images import DEFAULT_MAX_PIXELS, decode_image, is_image, read_image
from magicmirror.media.kind import media_kind
from magicmirror.media.overlay import draw_faces
from magicmirror.media.video import VideoInfo, iter_frames, open_video

__all__ = [
    "DEFAULT_MAX_PIXELS",
    "VideoInfo",
    "decode_image",
    "draw_faces",
    "is_image",
    "iter_frames",
    "media_kind",
    "open_video",
    "read_image",
]
