"""Video length and rate are counted while decoding, not read from the container: a raw MJPEG
stream (which declares no length) and a 2000-fps file are refused by the gateway's check and by
the worker's tracking step, before any frame is tracked."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.media.video import frame_cap, iter_frames, open_video, probe_video


def raw_mjpeg(path, seconds: float, fps: int = 25, size: int = 32):
    """Concatenated JPEGs (what a webcam dumps): OpenCV opens it and reports no usable length."""
    frames = [cv2.imencode(".jpg", np.full((size, size, 3), i % 250, np.uint8))[1].tobytes()
              for i in range(int(seconds * fps))]
    path.write_bytes(b"".join(frames))
    return path


def mp4(path, fps: float, n: int, size: int = 32):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (size, size))
    for i in range(n):
        writer.write(np.full((size, size, 3), i % 250, np.uint8))
    writer.release()
    return path


def test_frame_cap_is_rate_times_limit_with_the_rate_capped():
    assert frame_cap(25.0) == 1500 and frame_cap(2000.0) == 3600 and frame_cap(0.0) == 1800
    assert frame_cap(30.0, max_seconds=2.0) == 60


@pytest.mark.parametrize("suffix", [".mjpg", ".mp4"])
def test_a_120_s_raw_mjpeg_stream_is_refused_however_it_is_named(tmp_path, suffix):
    path = raw_mjpeg(tmp_path / f"long{suffix}", seconds=120)
    declared = open_video(path)
    assert declared.frame_count / max(declared.fps, 1) < 60  # what the container claims: short
    with pytest.raises(InputError, match="longer than 60 s"):
        probe_video(path)


def test_a_2000_fps_file_is_refused(tmp_path):
    path = mp4(tmp_path / "fast.mp4", fps=2000, n=200)
    with pytest.raises(InputError, match="2000 frames per second is over the limit of 60"):
        probe_video(path)


def test_a_video_within_the_limits_reports_its_counted_frames(tmp_path):
    info = probe_video(mp4(tmp_path / "ok.mp4", fps=10, n=30))
    assert info.frame_count == 30 and info.fps == pytest.approx(10.0)


def test_iter_frames_stops_past_its_cap(tmp_path):
    path = mp4(tmp_path / "ok.mp4", fps=10, n=30)
    assert len(list(iter_frames(path, max_frames=30))) == 30
    with pytest.raises(InputError, match="more than 10 frames"):
        list(iter_frames(path, max_frames=10))


@pytest.mark.parametrize("make", [lambda p: raw_mjpeg(p / "long.mjpg", seconds=120),
                                  lambda p: mp4(p / "fast.mp4", fps=2000, n=200)])
def test_the_worker_refuses_them_before_tracking(tmp_path, make, monkeypatch):
    import magicmirror.perception as perception
    from magicmirror.offline.track import VideoTrackOptions
    from services.worker.handlers.video import track_counted

    def no_model(*args, **kwargs):
        raise AssertionError("the landmark model was loaded for a video that should be refused")

    monkeypatch.setattr(perception, "create_landmarker", no_model)
    with pytest.raises(InputError, match="longer than 60 s|over the limit of 60"):
        track_counted(make(tmp_path), tmp_path / "models", VideoTrackOptions(), lambda *a: None)
