"""The tracker on real videos (../shared fixtures): fit error and expression weights that follow
landmark-distance signals."""

import numpy as np
import pytest

from magicmirror.frames import default_camera
from magicmirror.settings import get_settings
from magicmirror.tracking import Tracker
from magicmirror.tracking.calibration import (
    blendshapes_from_face_model,
    fit_identity,
    fit_rest_expression,
)
from magicmirror.tracking.signals import landmark_signals

pytestmark = pytest.mark.slow


def video_landmarks(path):
    """(T, 468, 3) video-mode landmarks, eyes re-drawn by the iris model (one eye a frame, the
    default: perception.eyes, perception.tracker), and the camera."""
    from magicmirror.media.video import iter_frames
    from magicmirror.perception import VideoFaceTracker, create_landmarker

    follower = VideoFaceTracker(create_landmarker(get_settings().model_dir, threads=1))
    marks = []
    for _, _, rgb in iter_frames(path):
        faces = follower.process(rgb)
        assert faces, "every frame of these clips shows the face"
        marks.append(faces[0].landmarks)
        size = rgb.shape[1], rgb.shape[0]
    return np.array(marks), default_camera(*size)


@pytest.fixture(scope="module", params=["d3", "d18"])
def tracked(request, faces_dir):
    from magicmirror.facemodel import load_builtin

    marks, K = video_landmarks(faces_dir / f"videos/liveportrait/{request.param}.mp4")
    face = load_builtin()
    sample = list(marks[:: len(marks) // 40])
    identity = fit_identity(face, sample, K)
    model = blendshapes_from_face_model(face, identity, fit_rest_expression(face, sample, K, identity))
    tracker = Tracker(model)
    state, results = tracker.new_state(), []
    for lm in marks:
        r, state = tracker.track(state, lm, None, K)
        results.append(r)
    return model, marks, results, request.param


def test_fit_error_is_small(tracked):
    _, _, results, _ = tracked
    assert not any(r.lost for r in results)
    assert np.mean([r.error_iod for r in results]) <= 0.03


@pytest.mark.parametrize("shape, signal, sign", [("jawOpen", "mouth_opening", 1), ("mouthSmile_L", "mouth_width", 1),
                                                 ("mouthSmile_R", "mouth_width", 1)])
def test_weights_follow_landmark_signals(tracked, shape, signal, sign):
    model, marks, results, _ = tracked
    w = np.array([r.weights[model.names.index(shape)] for r in results])
    assert np.corrcoef(w, sign * landmark_signals(marks)[signal])[0, 1] >= 0.8


@pytest.mark.parametrize("side", ["L", "R"])
def test_eye_blink_follows_the_upper_lid(tracked, side):
    """eyeBlink against the upper lid's height above the line through the eye's corners, on the
    same landmarks, whose lids are the iris model's (perception.eyes), not the 468-point mesh's,
    which hardly close. The upper lid, not the aperture, because a blink is the upper lid coming
    down, while a smile's cheek raise narrows the eye from below (tracking.signals): on d18 the
    left eye's aperture falls by 13 % of its median while the subject smiles with the upper lid open.

    Its dips below 70 % of the open eye's height (the clip's 90th percentile) find d18's two blinks
    (frames ~96, ~186) and, on d3, its blinks, its right-eye wink (~38), its downcast, nearly
    closed eyes (~49-158, ~213-254), looking down (~64-98: the lid follows the gaze) and its
    squeezed left-eye wink (frames 5-20), which eyeBlink misses (<= 0.12; browDown_L takes the
    lid at 1.0; the iris model puts that closed eye still ~45 % open) and the aperture shows too.
    The other dips are shallow (48-70 % of open: d18's right eye while smiling, a few on d3), and
    eyeBlink stays <= 0.23 at them."""
    model, marks, results, _ = tracked
    w = np.array([r.weights[model.names.index(f"eyeBlink_{side}")] for r in results])
    assert w.std() > 0 and np.corrcoef(w, -landmark_signals(marks)[f"upper_lid_{side}"])[0, 1] >= 0.8



@pytest.mark.parametrize("side", ["L", "R"])
def test_an_eye_narrowed_from_below_is_no_blink(tracked, side):
    """Frames whose lower lid is raised to under half its median depth below the corner line while
    the upper lid is at or above its median height (d18's smile, where the aperture falls to 0.76-
    0.88 of its median; d3's cheek raises): eyeBlink stays near 0 (measured <= 0.02)."""
    model, marks, results, _ = tracked
    sig = landmark_signals(marks)
    up, lo = sig[f"upper_lid_{side}"], sig[f"lower_lid_{side}"]
    narrowed = (lo < 0.5 * np.median(lo)) & (up >= np.median(up))
    w = np.array([r.weights[model.names.index(f"eyeBlink_{side}")] for r in results])
    assert narrowed.sum() >= 2 and w[narrowed].mean() < 0.05

# The aperture (upper to lower lid) on d18's left eye: 0.57 (d3 L 0.83, R 0.92; d18 R 0.88). The
# subject's smile (frames 115-155) raises the lower lid to as little as 18 % of its resting depth
# with the upper lid open, so the aperture narrows without a blink: an eyeBlink exactly linear in
# the upper lid's height would score 0.59 on it, and the tracked one raised by a constant over the
# smile peaks at ~0.75 (0.05-0.3 scanned).
APERTURE_GAPS = {("d18", "L")}


@pytest.mark.parametrize("side", ["L", "R"])
def test_eye_blink_follows_the_eye_aperture(tracked, side, request):
    """eyeBlink against the aperture between the (iris-model) lids, where no smile narrows it."""
    model, marks, results, clip = tracked
    if (clip, side) in APERTURE_GAPS:
        request.applymarker(pytest.mark.xfail(strict=True, reason=f"{clip}'s smile narrows the {side} eye from below"))
    w = np.array([r.weights[model.names.index(f"eyeBlink_{side}")] for r in results])
    a = -landmark_signals(marks)[f"eye_aperture_{side}"]
    assert w.std() > 0 and np.corrcoef(w, a)[0, 1] >= 0.8
