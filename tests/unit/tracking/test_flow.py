import dataclasses

import cv2
import numpy as np

from magicmirror.tracking import Tracker, TrackerSettings
from magicmirror.tracking.flow import FlowTerm, albedo_from_frame
from magicmirror.tracking.synthetic import make_sequence


def textured_frame(seed=0):
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.uniform(0, 255, (480, 640)).astype(np.float32), (0, 0), 4)


def test_flat_albedo_turns_the_term_off(model):
    assert not FlowTerm(model).active
    assert Tracker(model, TrackerSettings(mu_flow=1.0)).flow is None


def test_flow_rows_match_finite_differences_of_the_image_term(model):
    """d e / d w from the image gradient agrees with re-sampling the image at moved points."""
    seq = make_sequence(model, frames=1, noise_px=0.0, seed=4)
    gray = textured_frame()
    R, t, w = seq.R[0], seq.t[0], seq.weights[0]
    textured = dataclasses.replace(model, albedo=albedo_from_frame(model, w, R, t, seq.K, gray))
    flow = FlowTerm(textured)
    assert flow.active
    e, rows, mask = flow.residuals(w, R, t, seq.K, gray)
    assert len(e) > 50 and np.isfinite(rows).all()
    # the image-difference part of e is −dI·norm; α·Δρ changes only through α, measured apart
    j = model.names.index("jawOpen")
    step = np.zeros_like(w)
    step[j] = 0.02
    e2, _, mask2 = flow.residuals(w + step, R, t, seq.K, gray)
    both = mask2[mask]
    predicted = e[both] + rows[both] @ step
    assert np.corrcoef(predicted - e[both], e2[mask[mask2]] - e[both])[0, 1] > 0.7


def test_tracking_with_flow_on_stays_accurate(model):
    seq = make_sequence(model, frames=20, noise_px=1.0, seed=8)
    gray = textured_frame(1)
    textured = dataclasses.replace(
        model, albedo=albedo_from_frame(model, seq.weights[0], seq.R[0], seq.t[0], seq.K, gray)
    )
    tracker = Tracker(textured, TrackerSettings(mu_flow=1.0))
    assert tracker.flow is not None
    state = tracker.new_state()
    for lm in seq.landmarks:
        result, state = tracker.track(state, lm, gray, seq.K)
        assert not result.lost and np.isfinite(result.weights).all()
        assert result.error_iod < 0.05
