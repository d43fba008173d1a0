import dataclasses

import numpy as np
import pytest

from magicmirror.tracking import Tracker, TrackerSettings
from magicmirror.tracking.synthetic import make_sequence, rotation_error_deg


def run(tracker, seq, drop=()):
    state, out = tracker.new_state(), []
    for i, lm in enumerate(seq.landmarks):
        result, state = tracker.track(state, None if i in drop else lm, None, seq.K)
        out.append(result)
    return out


def errors(results, seq, frames=None):
    frames = range(len(results)) if frames is None else frames
    W = np.array([results[i].weights for i in frames])
    R = np.array([results[i].R for i in frames])
    idx = list(frames)
    return np.abs(W - seq.weights[idx]).mean(), rotation_error_deg(R, seq.R[idx])


@pytest.mark.parametrize("which", ["model", "ict_model"])
def test_synthetic_ground_truth_with_1px_noise(which, request):
    model = request.getfixturevalue(which)
    seq = make_sequence(model, frames=90, noise_px=1.0, seed=11)
    results = run(Tracker(model), seq)
    mae, rot = errors(results, seq)
    assert mae <= 0.05
    assert rot.max() <= 1.0
    assert all(r.quality == "good" and not r.lost for r in results)
    assert np.mean([r.error_iod for r in results]) < 0.03


@pytest.mark.parametrize("which", ["model", "ict_model"])
def test_noise_free_without_sparsity_reaches_the_minimum(which, request):
    """With μ_spa = μ_sm = 0 the energy's minimum is the ground truth: the solver must reach it.

    The builtin modes are linearly dependent on the landmarks (eyeLookIn_L vs eyeLookOut_L move
    the same points), so only the fit and the pose are unique there; ICT's weights are too."""
    model = request.getfixturevalue(which)
    seq = make_sequence(model, frames=40, noise_px=0.0, seed=5)
    results = run(Tracker(model, TrackerSettings(mu_spa=0.0, mu_sm=0.0)), seq)
    mae, rot = errors(results, seq)
    assert rot.max() < 0.05
    assert max(r.error_iod for r in results) < 1e-3
    if which == "ict_model":
        assert mae < 2e-3


def test_lost_frames_and_clean_reacquire(model):
    seq = make_sequence(model, frames=60, noise_px=1.0, seed=2)
    drop = set(range(20, 30))
    results = run(Tracker(model), seq, drop)
    assert [i for i, r in enumerate(results) if r.lost] == sorted(drop)
    assert all(r.R is None and r.weights is None and r.quality == "lost" for i, r in enumerate(results) if i in drop)
    # the first frame back is fitted from scratch (PnP + Gauss-Newton), not from the stale pose
    mae, rot = errors(results, seq, range(30, 60))
    assert rot.max() <= 1.0 and mae <= 0.05


def test_state_is_per_session(model):
    """One Tracker, two interleaved sessions: each gives what it gives alone."""
    a = make_sequence(model, frames=15, seed=3)
    b = make_sequence(model, frames=15, seed=4, max_yaw_deg=10)
    tracker = Tracker(model)
    alone = [r.weights for r in run(tracker, a)]
    sa, sb = tracker.new_state(), tracker.new_state()
    for i in range(15):
        ra, sa = tracker.track(sa, a.landmarks[i], None, a.K)
        _, sb = tracker.track(sb, b.landmarks[i], None, b.K)
        np.testing.assert_allclose(ra.weights, alone[i], atol=1e-6)


def test_garbage_landmarks_are_lost_not_a_crash(model):
    seq = make_sequence(model, frames=3, seed=1)
    tracker = Tracker(model)
    state = tracker.new_state()
    bad = [np.full((468, 3), np.nan, np.float32), np.zeros((468, 3), np.float32),
           np.random.default_rng(0).uniform(0, 640, (468, 3)).astype(np.float32)]
    for lm in bad:
        result, state = tracker.track(state, lm, None, seq.K)
        assert result.lost and state.R is None
    result, state = tracker.track(state, seq.landmarks[0], None, seq.K)
    assert not result.lost and result.error_iod < 0.03


def test_temporal_smoothing_lowers_jitter_on_still_frames(model):
    """Landmark noise σ = 0.13 px at an IOD of ~78 px moves a point ~0.3 % IOD from frame to
    frame, what MediaPipe's video mode shows on a still face (perception.tracker)."""
    seq = make_sequence(model, frames=50, noise_px=0.13, still=True, seed=6)

    def jitter(mu_sm):
        W = np.array([r.weights for r in run(Tracker(model, TrackerSettings(mu_sm=mu_sm)), seq)])[5:]
        return np.abs(np.diff(W, axis=0)).mean()

    assert jitter(TrackerSettings().mu_sm) <= 0.6 * jitter(0.0)


def _half_crossing(model, settings, shape="eyeBlink_L"):
    """Frame (interpolated) where `shape`'s weight first reaches 0.4 when the face's true weight
    steps 0 -> 0.8 over frames 30-33 on a still head (0.13 px landmark noise)."""
    base = make_sequence(model, frames=60, noise_px=0.0, still=True, seed=3)
    j = model.names.index(shape)
    weights = np.zeros((60, len(model.names)), np.float32)
    weights[:, j] = np.clip((np.arange(60) - 30) / 3.0, 0, 1) * 0.8
    pts = model.landmarks(model.evaluate(weights).astype(np.float64))
    cam = np.einsum("ij,tlj->tli", base.R[0], pts) + base.t[0]
    uv = cam[..., :2] / cam[..., 2:3] * base.K[0, 0] + base.K[:2, 2]
    uv += np.random.default_rng(0).normal(0, 0.13, uv.shape)
    marks = np.concatenate([uv, np.zeros((60, uv.shape[1], 1))], -1)
    tracker, w = Tracker(model, settings), []
    state = tracker.new_state()
    for lm in marks:
        r, state = tracker.track(state, lm, None, base.K)
        w.append(r.weights[j])
    k = int(np.argmax(np.array(w) >= 0.4))
    return k - 1 + (0.4 - w[k - 1]) / (w[k] - w[k - 1])


def test_motion_adaptive_smoothing_does_not_hold_a_blink_back(model):
    """The default (motion-adaptive) smoothing lags a blink by under a frame; the same weight held
    constant (sm_motion_iod = 0) lags it by more."""
    free = _half_crossing(model, TrackerSettings(mu_sm=0.0))
    assert _half_crossing(model, TrackerSettings()) - free <= 1.0
    assert _half_crossing(model, TrackerSettings(sm_motion_iod=0.0)) - free > 1.0


def test_pose_weights_fade_the_far_side_of_a_turned_head(model):
    """Frontal: every landmark whose surface faces the camera keeps its E_fea weight. Turned 60°
    about the vertical: the near side keeps most of its weights, the far side loses most of them."""
    import cv2

    tracker = Tracker(model)
    frontal, far = np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 1e6])  # far: the view is orthographic
    facing = tracker.normals[:, 2] >= tracker.settings.edge_on_cos
    np.testing.assert_allclose(tracker.pose_weights(frontal, far)[facing], tracker.c[facing], rtol=1e-9)
    turned = tracker.pose_weights(frontal @ cv2.Rodrigues(np.array([0.0, np.radians(60), 0.0]))[0], far)
    x = tracker.base[:, 0]
    sides = [turned[x > 1.0].sum() / tracker.c[x > 1.0].sum(), turned[x < -1.0].sum() / tracker.c[x < -1.0].sum()]
    assert min(sides) < 0.5 and max(sides) > 0.9
    assert np.all(turned <= tracker.c) and np.all(turned >= 0)


def test_far_side_guesses_do_not_pull_the_weights(model):
    """A head turning to ±50° whose far-side landmarks are guessed (pulled 4 % IOD towards the
    face's centre, as a detector places what it cannot see): weighting by how the surface faces the
    camera keeps the weights closer to the truth than uniform weights do."""
    seq = make_sequence(model, frames=90, noise_px=0.5, max_yaw_deg=50.0, seed=4)
    marks = seq.landmarks.copy()
    normals = Tracker(model).normals
    for f in range(len(marks)):
        hidden = -(normals @ seq.R[f].T)[:, 2] < 0.3
        centre = marks[f, :, :2].mean(axis=0)
        iod = np.linalg.norm(marks[f, 263, :2] - marks[f, 33, :2])
        pull = centre - marks[f, hidden, :2]
        marks[f, hidden, :2] += 0.04 * iod * pull / np.linalg.norm(pull, axis=1, keepdims=True)
    guessed = dataclasses.replace(seq, landmarks=marks)
    mae = {floor: errors(run(Tracker(model, TrackerSettings(edge_on_cos=floor)), guessed), seq)[0]
           for floor in (0.0, 0.2)}
    assert mae[0.2] < 0.8 * mae[0.0]
