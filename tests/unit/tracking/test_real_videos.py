"""The tracker on real videos (../shared fixtures): fit error and expression weights that follow
landmark-distance signals."""

import numpy as np
import pytest

from magicmirror.tracking import Tracker, default_camera
from magicmirror.tracking.calibration import blendshapes_from_face_model, fit_identity
from magicmirror.tracking.signals import landmark_signals

pytestmark = pytest.mark.slow


def video_landmarks(path):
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
    model = blendshapes_from_face_model(face, fit_identity(face, list(marks[:: len(marks) // 40]), K))
    tracker = Tracker(model)
    state, results = tracker.new_state(), []
    for lm in marks:
        r, state = tracker.track(state, lm, None, K)
        results.append(r)
    return model, marks, results


def test_fit_error_is_small(tracked):
    _, _, results = tracked
    assert not any(r.lost for r in results)
    assert np.mean([r.error_iod for r in results]) <= 0.03


@pytest.mark.parametrize("shape, signal, sign", [("jawOpen", "mouth_opening", 1), ("mouthSmile_L", "mouth_width", 1),
                                                 ("mouthSmile_R", "mouth_width", 1)])
def test_weights_follow_landmark_signals(tracked, shape, signal, sign):
    model, marks, results = tracked
    w = np.array([r.weights[model.names.index(shape)] for r in results])
    assert np.corrcoef(w, sign * landmark_signals(marks)[signal])[0, 1] >= 0.8


@pytest.mark.xfail(strict=True, reason="known gap: MediaPipe's 468 landmarks show no blink in these "
                   "clips (eye aperture never below ~75 % of open; d3's wink is missed), and the eye "
                   "narrowing that does occur comes with lowered brows, which the fit explains with browDown")
@pytest.mark.parametrize("side", ["L", "R"])
def test_eye_blink_follows_the_eye_aperture(tracked, side):
    model, marks, results = tracked
    w = np.array([r.weights[model.names.index(f"eyeBlink_{side}")] for r in results])
    a = -landmark_signals(marks)[f"eye_aperture_{side}"]
    assert w.std() > 0 and np.corrcoef(w, a)[0, 1] >= 0.8
