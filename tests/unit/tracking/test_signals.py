"""Landmark signals: the lids' heights above and below the corner line."""

import numpy as np

from magicmirror.tracking import landmark_sets as ls
from magicmirror.tracking.signals import landmark_signals


def eyes(upper: float, lower: float) -> np.ndarray:
    """(468, 3) px: an upright face with IOD 100 px (image y down), each eye's upper lid `upper` px
    above and its lower lid `lower` px below the line through its corners."""
    lm = np.zeros((468, 3))
    # (outer corner x, inner corner x): the subject's right eye is on the image's left
    for (outer, inner, up, lo), (xo, xi) in (
        ((ls.EYE_OUTER_R, ls.EYE_INNER_R, ls.LID_UPPER_R, ls.LID_LOWER_R), (100.0, 130.0)),
        ((ls.EYE_OUTER_L, ls.EYE_INNER_L, ls.LID_UPPER_L, ls.LID_LOWER_L), (200.0, 170.0)),
    ):
        lm[outer, :2], lm[inner, :2] = (xo, 100.0), (xi, 100.0)
        lm[list(up), :2] = ((xo + xi) / 2, 100.0 - upper)
        lm[list(lo), :2] = ((xo + xi) / 2, 100.0 + lower)
    return lm


def rotated(lm: np.ndarray, degrees: float, scale: float) -> np.ndarray:
    a = np.radians(degrees)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    out = lm.copy()
    out[:, :2] = (lm[:, :2] - 150.0) @ R.T * scale + 320.0
    return out


def test_lid_heights_are_signed_from_the_corner_line_and_follow_the_face():
    for lm in (eyes(6.0, 4.0), rotated(eyes(6.0, 4.0), 25.0, 2.0), rotated(eyes(6.0, 4.0), -40.0, 0.5)):
        s = landmark_signals(lm[None])
        for side in "LR":
            assert np.isclose(s[f"upper_lid_{side}"][0], 0.06) and np.isclose(s[f"lower_lid_{side}"][0], 0.04)
            assert np.isclose(s[f"eye_aperture_{side}"][0], 0.10)


def test_a_lid_past_the_corner_line_is_negative():
    s = landmark_signals(eyes(-2.0, -1.0)[None])
    assert np.isclose(s["upper_lid_L"][0], -0.02) and np.isclose(s["lower_lid_R"][0], -0.01)
