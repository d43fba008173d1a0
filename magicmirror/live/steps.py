"""The per-frame named steps of a live session: decode -> landmarks -> track -> translate -> encode.

Each step is a small function over arrays and library objects (no Redis, no sockets), so it can
be timed and tested alone; magicmirror.live.pipeline strings them together per session.
"""

from __future__ import annotations

import io

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel
from magicmirror.live.wire import encode_vertices, image_format
from magicmirror.proto_gen import live_pb2 as pb

# cv2.IMREAD_REDUCED_COLOR_2 is BGR; its reduction bit with RGB output
_HALF_RGB = (cv2.IMREAD_REDUCED_COLOR_2 & ~cv2.IMREAD_COLOR) | cv2.IMREAD_COLOR_RGB


def decode_frame(frame: pb.LiveFrame, max_pixels: int, reduction: int = 1) -> np.ndarray:
    """The frame's JPEG/WebP bytes -> (h, w, 3) uint8 RGB; InputError if they do not decode or
    the image's size differs from the frame's declared width x height.

    reduction 2: a JPEG at half size, ((h + 1) // 2, (w + 1) // 2), scaled in libjpeg's DCT
    (0.51 against 0.78 ms for a 512x512 frame); VideoFaceTracker.reduction() says when a face
    is big enough for it. WebP is always decoded whole.

    Pillow reads only the header (so a lying header never allocates), then OpenCV decodes
    straight to RGB: about 3x faster than media.images.decode_image's full Pillow path, which
    also copies for EXIF orientation and mode conversion that canvas-encoded frames never need.
    """
    name = f"frame {frame.seq}"
    try:
        with Image.open(io.BytesIO(frame.image)) as img:
            w, h = img.size
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        raise InputError(f"{name}: not a readable JPEG/WebP ({exc})") from None
    if (w, h) != (frame.width, frame.height):
        raise InputError(f"{name}: image is {w}x{h} but the frame says {frame.width}x{frame.height}")
    if w * h > max_pixels:
        raise InputError(f"{name}: {w}x{h} is over the limit of {max_pixels:,} pixels")
    half = reduction == 2 and image_format(frame.image) == "jpeg"
    rgb = cv2.imdecode(np.frombuffer(frame.image, np.uint8), _HALF_RGB if half else cv2.IMREAD_COLOR_RGB)
    if rgb is None or rgb.shape[:2] != (((h + 1) // 2, (w + 1) // 2) if half else (h, w)):
        raise InputError(f"{name}: the image data is truncated or corrupt")
    return rgb


def find_face(face_tracker, rgb: np.ndarray, scale: float = 1.0):
    """Video-mode face (perception.Face: landmarks (468, 3) float32 frame px, iris offsets), None
    if no face. face_tracker: perception.VideoFaceTracker(max_faces=1), which keeps the previous
    frame's ROI and detects only when it lost the face; scale: rgb is the frame reduced by it."""
    faces = face_tracker.process(rgb, scale)
    return faces[0] if faces else None


def regular_vertices(model: BlendshapeModel, weights: np.ndarray) -> np.ndarray:
    """(k,) weights -> (n, 3) float32 model-frame vertices F(w), cm."""
    return model.evaluate(weights.astype(np.float32)).astype(np.float32, copy=False)


def fill_result(result: pb.LiveResult, frame_result, vertices: np.ndarray | None,
                encoding: int, apple_weights: np.ndarray | None) -> None:
    """Write pose, weights (Apple's 52 in APPLE_NAMES order, as the driver's tracker gives them)
    and encoded vertices of a tracked frame into `result` (encode step)."""
    if frame_result.lost or vertices is None or apple_weights is None:
        result.lost = True
        return
    result.rotation.extend(np.asarray(frame_result.R, dtype=np.float32).ravel().tolist())
    result.translation.extend(np.asarray(frame_result.t, dtype=np.float32).ravel().tolist())
    result.weights.extend(np.asarray(apple_weights, np.float32).tolist())
    result.vertices = encode_vertices(vertices, encoding)
    result.vertex_encoding = encoding
