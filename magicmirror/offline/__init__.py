"""The offline video path shared by `magicmirror track` and the worker's video job: a video file
-> a take (track_video), and the H.264 preview of an avatar acting it (preview)."""

from magicmirror.offline.track import VideoTrackOptions, avatar_focal_ratio, track_video

__all__ = ["VideoTrackOptions", "avatar_focal_ratio", "track_video"]
