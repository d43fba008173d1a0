"""Gaze: the eyeLook* weights from the iris model's iris centres (perception.eyes.iris_offset).

The builtin rig's eyeLook* shapes move only the lids, and the 468 landmarks carry no iris, so the
tracking fit cannot see where the eyes look. The iris centre's offset from the eye corners'
midpoint (over the corner distance) is nearly linear in the eyeball's turn for the angles people
look at: an eyeball of radius r turned by a moves the iris by r sin(a), about 0.2 of a 3 cm eye
at the 30 deg that eyeLookOut = 1 turns the avatar's eye (facemodel.head_parts), 0.15 at 22 deg up.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

FULL_SIDEWAYS = 0.20  # iris offset (corner distances) at eyeLookOut / eyeLookIn = 1
FULL_UP = 0.15        # at eyeLookUp = 1
FULL_DOWN = 0.15      # at eyeLookDown = 1
NAMES = tuple(f"eyeLook{d}_{s}" for s in "LR" for d in ("Out", "In", "Up", "Down"))


def gaze_weights(iris_offsets: dict) -> dict[str, float]:
    """{"L" | "R": (2,) offset, x towards the image's right, y up} -> {eyeLook*_<side>: weight in
    [0, 1]} for the sides given. The image's right is the subject's left (a non-mirrored frame):
    the left eye looks out, the right eye in."""
    out = {}
    for side, offset in iris_offsets.items():
        x, y = float(offset[0]), float(offset[1])
        towards_left = x / FULL_SIDEWAYS
        out_w, in_w = (towards_left, -towards_left) if side == "L" else (-towards_left, towards_left)
        out.update({f"eyeLookOut_{side}": out_w, f"eyeLookIn_{side}": in_w,
                    f"eyeLookUp_{side}": y / FULL_UP, f"eyeLookDown_{side}": -y / FULL_DOWN})
    return {k: float(np.clip(v, 0.0, 1.0)) for k, v in out.items()}


def with_gaze(weights: np.ndarray, names: Sequence[str], iris_offsets: dict | None) -> np.ndarray:
    """(k,) weights in `names` order with their eyeLook* replaced by gaze_weights (unchanged
    without iris offsets or where the rig has no such shape)."""
    if not iris_offsets:
        return weights
    out = np.array(weights, copy=True)
    index = {n: i for i, n in enumerate(names)}
    for name, value in gaze_weights(iris_offsets).items():
        if name in index:
            out[index[name]] = value
    return out
