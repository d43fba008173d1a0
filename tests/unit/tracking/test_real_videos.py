"""The tracker on real videos (../shared fixtures): fit error and expression weights that follow
landmark-distance signals."""

import numpy as np
import pytest

from magicmirror.tracking import Tracker, default_camera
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

    follower = VideoFaceTracker(create_landmarker(threads=1))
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


# d18's subject's left eye: 0.57 (d3 L 0.83, R 0.92; d18 R 0.88). Its two blinks are found, but
# between them the lid narrows by ~10 % of open while the subject smiles (frames 115-155), which
# the fit gives to browDown, not to eyeBlink (0.73 when the iris model's brows replace the mesh's
# too, but that raises the reprojection error; perception.eyes).
KNOWN_GAPS = {("d18", "L")}


@pytest.mark.parametrize("side", ["L", "R"])
def test_eye_blink_follows_the_eye_aperture(tracked, side, request):
    """eyeBlink against the eye aperture measured on the same landmarks, whose lids are the iris
    model's (perception.eyes), not the 468-point mesh's, which hardly close."""
    model, marks, results, clip = tracked
    if (clip, side) in KNOWN_GAPS:
        request.applymarker(pytest.mark.xfail(strict=True, reason=f"known gap on {clip} eyeBlink_{side}"))
    w = np.array([r.weights[model.names.index(f"eyeBlink_{side}")] for r in results])
    a = -landmark_signals(marks)[f"eye_aperture_{side}"]
    assert w.std() > 0 and np.corrcoef(w, a)[0, 1] >= 0.8
