"""Read videos frame by frame as (h, w, 3) uint8 RGB with OpenCV, refusing undecodable files."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError

MAX_FPS = 60.0         # frames per second a video may declare; more is refused, not resampled
MAX_SECONDS = 60.0     # video length, counted in decoded frames (containers' claims are not trusted)
ASSUMED_FPS = 30.0     # for a stream that declares no rate (raw MJPEG): its length is frames / 30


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


def frame_cap(fps: float, max_seconds: float = MAX_SECONDS, max_fps: float = MAX_FPS) -> int:
    """Most frames a video of `fps` may have: min(fps, max_fps) x max_seconds (fps 0: assumed)."""
    rate = fps if fps > 0 else ASSUMED_FPS
    return int(min(rate, max_fps) * max_seconds + 0.5)


def check_rate(info: VideoInfo, name: str, max_fps: float = MAX_FPS) -> None:
    """InputError for a declared frame rate over max_fps (a 2000-fps file is 1 s of 2000 frames)."""
    if info.fps > max_fps:
        raise InputError(f"{name}: {info.fps:g} frames per second is over the limit of "
                         f"{max_fps:g}; re-encode it at {max_fps:g} fps or less")


def count_frames(path: str | Path, max_frames: int) -> int:
    """Frames that decode (grabbed, not converted), counting stops at max_frames + 1, so a
    stream that lies about its length costs at most that many grabs."""
    cap = _capture(Path(path))
    try:
        count = 0
        while count <= max_frames and cap.grab():
            count += 1
        return count
    finally:
        cap.release()


def probe_video(path: str | Path, max_seconds: float = MAX_SECONDS, max_fps: float = MAX_FPS,
                name: str | None = None) -> VideoInfo:
    """open_video, then the rate checked and the frames counted while decoding: InputError for
    over max_fps or over max_seconds (frames / fps). The returned frame_count is the counted one."""
    info = open_video(path)
    name = name or str(path)
    check_rate(info, name, max_fps)
    cap = frame_cap(info.fps, max_seconds, max_fps)
    frames = count_frames(path, cap)
    if frames > cap:
        raise InputError(f"{name}: longer than {max_seconds:g} s (over {cap} frames at "
                         f"{info.fps if info.fps > 0 else ASSUMED_FPS:g} fps); trim it")
    return VideoInfo(fps=info.fps, frame_count=frames, width=info.width, height=info.height)


def iter_frames(path: str | Path, max_frames: int | None = None
                ) -> Iterator[tuple[int, float, np.ndarray]]:
    """Yield (index, time_s, (h, w, 3) uint8 RGB) until the first frame that does not decode;
    InputError when a frame past `max_frames` decodes (the length is counted, not believed).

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
            if max_frames is not None and index >= max_frames:
                raise InputError(f"{path.name}: more than {max_frames} frames; trim it")
            t = index / info.fps if info.fps > 0 else cap.get(cv2.CAP_PROP_POS_MSEC) / 1e3
            yield index, float(t), cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
            index += 1
    finally:
        cap.release()
