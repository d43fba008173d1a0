"""Expression signals measured directly on 468-point landmarks, in inter-ocular distances.

Independent of any face model: the checks compare them with tracked weights (jawOpen ~ mouth
opening, eyeBlink ~ −upper-lid height, mouthSmile ~ mouth width).

Blinks are read from the upper lid alone. A blink is the upper lid coming down (levator
relaxation; the lower lid hardly moves, and the builtin pack's eyeBlink moves the upper lid
11× as far as the lower); a smile's cheek raise narrows the eye from below (ARKit's eyeSquint).
The aperture mixes the two: on liveportrait d18, whose subject smiles with the lower lid raised
to as little as 18 % of its resting depth and the upper lid open, the aperture falls by 13 % of
its median during the smile and correlates only 0.59 with the upper lid's height. The upper
lid's height is taken from the line through the eye's corners, so it also falls when the eye
looks down (the lid follows the gaze; d3, frames ~64-98: to 24-40 % of its open height, the
aperture to 54-60 %).
"""

from __future__ import annotations

import numpy as np

from magicmirror.tracking import landmark_sets as ls


def _dist(lm: np.ndarray, a, b) -> np.ndarray:
    return np.linalg.norm(lm[..., a, :2] - lm[..., b, :2], axis=-1)


def _height_above_corners(lm: np.ndarray, points, left_corner: int, right_corner: int) -> np.ndarray:
    """(..., 468, >=2) landmarks -> (...,) mean signed distance of `points` from the line through
    the eye's corners (left/right as seen in the image of an upright face), positive towards the
    brow, same units."""
    a, b = lm[..., left_corner, :2], lm[..., right_corner, :2]
    d = b - a
    up = np.stack([d[..., 1], -d[..., 0]], axis=-1) / np.linalg.norm(d, axis=-1, keepdims=True)  # image y is down
    return ((lm[..., list(points), :2] - a[..., None, :]) * up[..., None, :]).sum(-1).mean(-1)


def landmark_signals(landmarks: np.ndarray) -> dict[str, np.ndarray]:
    """(T, 468, 3) landmarks (px) -> {name: (T,) float64} with names mouth_opening,
    eye_aperture_L/R (upper to lower lid), upper_lid_L/R (upper lid above the corner line),
    lower_lid_L/R (lower lid below it) and mouth_width; each divided by that frame's IOD."""
    lm = np.asarray(landmarks, np.float64)
    iod = ls.interocular(lm)
    # the subject's right eye is on the image's left: outer corner left; the left eye's inner corner is
    corners = {"R": (ls.EYE_OUTER_R, ls.EYE_INNER_R), "L": (ls.EYE_INNER_L, ls.EYE_OUTER_L)}
    lids = {"R": (ls.LID_UPPER_R, ls.LID_LOWER_R), "L": (ls.LID_UPPER_L, ls.LID_LOWER_L)}
    out = {"mouth_opening": _dist(lm, ls.LIP_INNER_UPPER, ls.LIP_INNER_LOWER) / iod,
           "mouth_width": _dist(lm, ls.MOUTH_CORNER_L, ls.MOUTH_CORNER_R) / iod}
    for side, (upper, lower) in lids.items():
        out[f"eye_aperture_{side}"] = _dist(lm, list(upper), list(lower)).mean(-1) / iod
        out[f"upper_lid_{side}"] = _height_above_corners(lm, upper, *corners[side]) / iod
        out[f"lower_lid_{side}"] = -_height_above_corners(lm, lower, *corners[side]) / iod
    return out


# weight name -> (signal, sign): the weight should rise with sign·signal
WEIGHT_SIGNALS = {
    "jawOpen": ("mouth_opening", 1.0),
    "eyeBlink_L": ("upper_lid_L", -1.0),
    "eyeBlink_R": ("upper_lid_R", -1.0),
    "mouthSmile_L": ("mouth_width", 1.0),
    "mouthSmile_R": ("mouth_width", 1.0),
}
