"""The video job's preview: each input frame beside the avatar acting it, turning with the head,
as H.264 (yuv420p, faststart: browsers play it while it downloads) through imageio-ffmpeg's ffmpeg.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import MagicMirrorError

CV_TO_MODEL = np.diag([1.0, -1.0, -1.0])  # tracking's R -> the head's rotation from frontal
FILL = 0.9  # the bounding sphere of every posed frame fits the view: the whole head, never cut


def posed_frames(vertices: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """(F, n, 3) cm model-frame vertices, (F, 3, 3) tracking rotations -> (F, n, 3) cm, each
    frame turned by the head's rotation from frontal (diag(1, −1, −1)·R) about the first frame's
    bounding-box centre: the avatar turns as the driver's head does."""
    v = np.asarray(vertices, np.float64)
    centre = 0.5 * (v[0].min(0) + v[0].max(0))
    heads = CV_TO_MODEL @ np.asarray(rotations, np.float64)
    return np.einsum("fij,fnj->fni", heads, v - centre) + centre


def framing_camera(frames: np.ndarray, size: int):
    """A front camera (texture.render.ViewCamera) that holds every frame whole: fitted to the
    bounding box of all of them."""
    from magicmirror.texture.render import orbit_camera

    box = np.stack([frames.reshape(-1, 3).min(0), frames.reshape(-1, 3).max(0)])
    return orbit_camera(box, 0.0, size=size, fill=FILL)


class H264Writer:
    """Frames (h, w, 3) uint8 RGB -> an .mp4 in H.264 yuv420p with the index at the front."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path, self.fps, self._gen = Path(path), float(fps), None

    def write(self, rgb: np.ndarray) -> None:
        if self._gen is None:
            import imageio_ffmpeg

            h, w = rgb.shape[:2]
            if h % 2 or w % 2:
                raise ValueError(f"H.264 yuv420p needs even frame sizes, got {w}x{h}")
            self._gen = imageio_ffmpeg.write_frames(
                str(self.path), (w, h), fps=self.fps, codec="libx264", pix_fmt_in="rgb24",
                pix_fmt_out="yuv420p", quality=None, macro_block_size=1,
                output_params=["-movflags", "+faststart", "-crf", "23", "-preset", "veryfast"],
                ffmpeg_log_level="error")
            self._gen.send(None)
        self._gen.send(np.ascontiguousarray(rgb, np.uint8))

    def close(self) -> None:
        if self._gen is not None:
            try:
                self._gen.close()
            except RuntimeError as exc:
                raise MagicMirrorError(f"ffmpeg could not write {self.path.name}: {exc}") from None
            self._gen = None


def write_preview(path: Path, video_frames: Iterable[np.ndarray], vertices: np.ndarray,
                  rotations: np.ndarray, fps: float, triangles: np.ndarray, texture: tuple,
                  height: int = 360, progress: Callable[[float], None] | None = None) -> int:
    """Each video frame (RGB) beside the mesh (vertices (F, n, 3) cm) turned by its head rotation
    (F, 3, 3), rendered from the front at `height` px; texture = (RGB, uv, triangle_uv). Frames
    written."""
    from magicmirror.texture.render import render

    posed = posed_frames(vertices, rotations)
    camera = framing_camera(posed, height)
    writer, count = H264Writer(path, fps), 0
    try:
        for index, rgb in enumerate(video_frames):
            if index >= len(posed):
                break
            scale = height / rgb.shape[0]
            left = cv2.resize(rgb, (max(2, round(rgb.shape[1] * scale / 2) * 2), height))
            right, _ = render(posed[index], triangles, texture[1], texture[2], texture[0], camera)
            writer.write(np.concatenate([left, right], axis=1))
            count += 1
            if progress is not None and index % 10 == 0:
                progress(index / len(posed))
    finally:
        writer.close()
    return count


def probe_video(path: Path) -> tuple[str, str]:
    """(codec, pixel format) of a video file's first video stream, as ffmpeg reports them."""
    import re
    import subprocess

    import imageio_ffmpeg

    report = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path)],
                            capture_output=True, text=True, timeout=60).stderr
    found = re.search(r"Video: (\w+)[^,]*, (\w+)", report)
    if found is None:
        raise MagicMirrorError(f"{path}: ffmpeg finds no video stream")
    return found.group(1), found.group(2)


def moov_before_mdat(mp4: bytes) -> bool:
    """True when the MP4's index (moov box) precedes its media data (mdat): 'faststart'."""
    offset, order = 0, []
    while offset + 8 <= len(mp4):
        size, kind = int.from_bytes(mp4[offset:offset + 4], "big"), mp4[offset + 4:offset + 8]
        order.append(kind)
        if size == 1:
            size = int.from_bytes(mp4[offset + 8:offset + 16], "big")
        if size < 8:
            break
        offset += size
    return b"moov" in order and b"mdat" in order and order.index(b"moov") < order.index(b"mdat")
