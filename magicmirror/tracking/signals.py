"""Expression signals measured directly on 468-point landmarks, in inter-ocular distances.

Independent of any face model: the checks compare them with tracked weights (jawOpen ~ mouth
opening, eyeBlink ~ −eye aperture, mouthSmile ~ mouth width).
"""

from __future__ import annotations

import numpy as np

from magicmirror.tracking import landmark_sets as ls


def _dist(lm: np.ndarray, a, b) -> np.ndarray:
    return np.linalg.norm(lm[..., a, :2] - lm[..., b, :2], axis=-1)


def landmark_signals(landmarks: np.ndarray) -> dict[str, np.ndarray]:
    """(T, 468, 3) landmarks (px) -> {name: (T,) float64} with names mouth_opening,
    eye_aperture_L, eye_aperture_R, mouth_width; each divided by that frame's IOD."""
    lm = np.asarray(landmarks, np.float64)
    iod = ls.interocular(lm)
    return {
        "mouth_opening": _dist(lm, ls.LIP_INNER_UPPER, ls.LIP_INNER_LOWER) / iod,
        "eye_aperture_L": _dist(lm, list(ls.LID_UPPER_L), list(ls.LID_LOWER_L)).mean(-1) / iod,
        "eye_aperture_R": _dist(lm, list(ls.LID_UPPER_R), list(ls.LID_LOWER_R)).mean(-1) / iod,
        "mouth_width": _dist(lm, ls.MOUTH_CORNER_L, ls.MOUTH_CORNER_R) / iod,
    }


# weight name -> (signal, sign): the weight should rise with sign·signal
WEIGHT_SIGNALS = {
    "jawOpen": ("mouth_opening", 1.0),
    "eyeBlink_L": ("eye_aperture_L", -1.0),
    "eyeBlink_R": ("eye_aperture_R", -1.0),
    "mouthSmile_L": ("mouth_width", 1.0),
    "mouthSmile_R": ("mouth_width", 1.0),
}
