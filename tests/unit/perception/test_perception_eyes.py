"""Eye refinement with the iris model: lids that close on a real blink; corners, z and the rest of
the mesh kept."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.perception import VideoFaceTracker
from magicmirror.perception.eyes import WRITTEN
from magicmirror.settings import get_settings
from magicmirror.tracking.signals import landmark_signals


@pytest.fixture(scope="module")
def mesh_only():
    from magicmirror.errors import ModelFilesMissing
    from magicmirror.perception import create_landmarker

    try:
        return create_landmarker(get_settings().model_dir, threads=1, eyes=False)
    except ModelFilesMissing as exc:
        pytest.skip(str(exc))


def _apertures(landmarks: np.ndarray) -> np.ndarray:
    sig = landmark_signals(landmarks[None])
    return np.array([sig["eye_aperture_L"][0], sig["eye_aperture_R"][0]])


def test_refined_lids_close_on_a_blink_the_mesh_misses(landmarker, mesh_only, faces_dir):
    """liveportrait d18: eyes open at frame 50, closed in a blink at frame 95."""
    from magicmirror.media import iter_frames

    refined, mesh = VideoFaceTracker(landmarker, eyes_per_frame=2), VideoFaceTracker(mesh_only)
    marks = {}
    for i, _, rgb in iter_frames(faces_dir / "videos/liveportrait/d18.mp4"):
        a, b = refined.process(rgb)[0].landmarks, mesh.process(rgb)[0].landmarks
        if i in (50, 95):
            marks[i] = a, b
        if i == 95:
            break
    assert np.all(_apertures(marks[95][0]) < 0.6 * _apertures(marks[50][0]))
    assert np.all(_apertures(marks[95][1]) > 0.7 * _apertures(marks[50][1]))  # the mesh hardly closes


@pytest.mark.parametrize("eyes_per_frame", [1, 2])
def test_eye_runs_and_what_is_written(landmarker, mesh_only, astronaut, eyes_per_frame):
    refined = VideoFaceTracker(landmarker, eyes_per_frame=eyes_per_frame, eye_still=0.0)
    mesh = VideoFaceTracker(mesh_only)
    written = np.concatenate(list(WRITTEN.values()))
    untouched = np.setdiff1d(np.arange(468), written)
    n = 6
    for _ in range(n):
        a, b = refined.process(astronaut)[0].landmarks, mesh.process(astronaut)[0].landmarks
        np.testing.assert_allclose(a[untouched], b[untouched], atol=1e-4)  # same ROIs, same mesh (pixels)
        np.testing.assert_allclose(a[written, 2], b[written, 2], atol=1e-4)
        assert np.abs(a[written, :2] - b[written, :2]).max() > 0.5
    # a new track refines both eyes, then one (or both) a frame
    assert refined.eye_runs == 2 + (n - 1) * eyes_per_frame
    with pytest.raises(ValueError):
        VideoFaceTracker(landmarker, eyes_per_frame=3)


def test_a_still_eye_waits_for_its_age_and_a_moving_one_is_refined(landmarker, astronaut):
    """On a repeated image no eye moves: after the new track's two runs each eye is seen again only
    once it is eye_max_age frames old, the older one first; a lid moved past eye_still is due."""
    from magicmirror.perception.tracker import eye_shape

    follower = VideoFaceTracker(landmarker, eye_still=0.012, eye_max_age=6)
    for _ in range(14):
        follower.process(astronaut)
    assert follower.eye_runs == 2 + 4  # frames 6, 7, 12 and 13 of 0..13
    mesh = follower.process(astronaut)[0].landmarks.copy()
    shapes = {side: eye_shape(mesh, side) for side in ("R", "L")}
    width = float(np.hypot(*(mesh[33, :2] - mesh[133, :2])))
    mesh[WRITTEN["L"][3], 1] += 0.02 * width
    now = {side: eye_shape(mesh, side) for side in ("R", "L")}
    due = follower._due_eyes(now, frames=16, offsets={"R": 0, "L": 0}, shapes=shapes, refined_at={"R": 14, "L": 15})
    assert due == {"L"}
    assert follower._due_eyes(now, 16, {"R": 0, "L": 0}, now, {"R": 14, "L": 15}) == set()
