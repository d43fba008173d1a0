"""open_video / iter_frames on a video written here, and the refusal of undecodable ones."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.media import iter_frames, media_kind, open_video


@pytest.fixture()
def clip(tmp_path):
    """12 frames, 64×48, 10 fps; frame i is solid red with green = 20 i (RGB)."""
    path = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (64, 48))
    assert writer.isOpened()
    for i in range(12):
        writer.write(np.full((48, 64, 3), (0, 20 * i, 220), np.uint8))  # BGR
    writer.release()
    return path


def test_open_video_reports_the_stream(clip):
    info = open_video(clip)
    assert (info.width, info.height, info.frame_count) == (64, 48, 12)
    assert info.fps == pytest.approx(10.0)
    assert media_kind(clip) == "video"


def test_iter_frames_yields_rgb_in_order(clip):
    frames = list(iter_frames(clip))
    assert [i for i, _, _ in frames] == list(range(12))
    assert [t for _, t, _ in frames] == pytest.approx([i / 10 for i in range(12)])
    for i, _, rgb in frames:
        assert rgb.shape == (48, 64, 3) and rgb.dtype == np.uint8
        r, g, b = rgb[24, 32].astype(int)
        assert r > 200 and b < 20 and abs(g - 20 * i) < 12


def test_truncated_video_is_refused(clip, tmp_path):
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(clip.read_bytes()[:300])
    with pytest.raises(InputError, match="cut.mp4"):
        open_video(cut)


def test_not_a_video(tmp_path):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"this is not a video at all" * 40)
    with pytest.raises(InputError, match="junk.mp4"):
        open_video(junk)
    with pytest.raises(InputError, match="no such file"):
        open_video(tmp_path / "missing.mp4")
