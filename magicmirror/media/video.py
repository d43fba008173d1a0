"""Read videos frame by frame as (h, w, 3) uint8 RGB with OpenCV, refusing undecodable files."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError


@dataclass(frozen=True)
class VideoInfo:
    """fps (frames per second; 0 where the container does not say), frame_count (the container's
    claim, may overstate what decodes), width and height in pixels."""

    fps: float
    frame_count: int
    width: int
    height: int


def _capture(path: Path) -> cv2.VideoCapture:
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        cap.release()
        raise InputError(f"{path}: not a video OpenCV can open (unknown container or codec)")
    return cap


def open_video(path: str | Path) -> VideoInfo:
    """Probe a video: InputError unless it opens and its first frame decodes."""
    path = Path(path)
    cap = _capture(path)
    try:
        ok, frame = cap.read()
        if not ok or frame is None or frame.size == 0:
            raise InputError(f"{path}: the video opens but no frame decodes (corrupt or truncated)")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        return VideoInfo(fps=fps if np.isfinite(fps) else 0.0, frame_count=max(count, 0),
                         width=frame.shape[1], height=frame.shape[0])
    finally:
        cap.release()


def iter_frames(path: str | Path) -> Iterator[tuple[int, float, np.ndarray]]:
    """Yield (index, time_s, (h, w, 3) uint8 RGB) until the first frame that does not decode.

    time_s is index / fps (0-based), or the container's timestamp where fps is unknown.
    """
    path = Path(path)
    info = open_video(path)
    cap = _capture(path)
    try:
        index = 0
        while True:
            ok, frame = cap.read()
            if not ok or frame is None:
                return
            t = index / info.fps if info.fps > 0 else cap.get(cv2.CAP_PROP_POS_MSEC) / 1e3
            yield index, float(t), cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
            index += 1
    finally:
        cap.release()
