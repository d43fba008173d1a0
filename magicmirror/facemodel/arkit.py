"""The blendshape vocabulary: internally ARKit's names with _L/_R suffixes (subject's left/right);
at every export boundary Apple's exact 52 (APPLE_NAMES, Apple's spelling and order).

Internally browInnerUp and cheekPuff are split into _L/_R as ICT-FaceKit does, and there is no
tongueOut (the face models have no tongue), so the internal vocabulary has 53 names. ArkitMap is the
one place that converts: weights (mean of a split pair; tongueOut 0), morph-target deltas (sum of a
split pair; tongueOut a zero delta) and Apple weights back (a merged value to both halves).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

NAMES: tuple[str, ...] = (
    "browDown_L", "browDown_R", "browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R",
    "cheekPuff_L", "cheekPuff_R", "cheekSquint_L", "cheekSquint_R",
    "eyeBlink_L", "eyeBlink_R", "eyeLookDown_L", "eyeLookDown_R", "eyeLookIn_L", "eyeLookIn_R",
    "eyeLookOut_L", "eyeLookOut_R", "eyeLookUp_L", "eyeLookUp_R", "eyeSquint_L", "eyeSquint_R",
    "eyeWide_L", "eyeWide_R",
    "jawForward", "jawLeft", "jawOpen", "jawRight",
    "mouthClose", "mouthDimple_L", "mouthDimple_R", "mouthFrown_L", "mouthFrown_R", "mouthFunnel",
    "mouthLeft", "mouthLowerDown_L", "mouthLowerDown_R", "mouthPress_L", "mouthPress_R", "mouthPucker",
    "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthSmile_L", "mouthSmile_R", "mouthStretch_L", "mouthStretch_R", "mouthUpperUp_L", "mouthUpperUp_R",
    "noseSneer_L", "noseSneer_R",
)


def to_apple(name: str) -> str:
    """'eyeBlink_L' -> 'eyeBlinkLeft'; 'browInnerUp_L' -> 'browInnerUp', 'cheekPuff_R' -> 'cheekPuff'
    (Apple has one of each); an Apple name stays as it is."""
    for single in ("browInnerUp", "cheekPuff"):
        if name.startswith(single):
            return single
    if name.endswith("_L"):
        return name[:-2] + "Left"
    if name.endswith("_R"):
        return name[:-2] + "Right"
    return name


def mirror(name: str) -> str:
    """The name of the same shape on the other side ('eyeBlink_L' <-> 'eyeBlink_R'; 'jawLeft' <-> 'jawRight')."""
    swaps = {"_L": "_R", "_R": "_L"}
    if name[-2:] in swaps:
        return name[:-2] + swaps[name[-2:]]
    for a, b in (("Left", "Right"), ("Right", "Left")):
        if name.endswith(a):
            return name[: -len(a)] + b
    return name


# Apple's ARFaceAnchor.BlendShapeLocation, in the order of its documentation (eyes left then right,
# jaw, mouth, brows, cheeks, nose, tongue): what ARKit, MediaPipe, VRoid Perfect Sync and Ready
# Player Me name their shapes.
APPLE_NAMES: tuple[str, ...] = (
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft", "eyeSquintLeft",
    "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
    "eyeSquintRight", "eyeWideRight",
    "jawForward", "jawLeft", "jawRight", "jawOpen",
    "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft", "mouthRight", "mouthSmileLeft", "mouthSmileRight",
    "mouthFrownLeft", "mouthFrownRight", "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft",
    "mouthStretchRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
    "mouthUpperUpRight",
    "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight",
    "cheekPuff", "cheekSquintLeft", "cheekSquintRight",
    "noseSneerLeft", "noseSneerRight",
    "tongueOut",
)


def is_apple(names: Sequence[str]) -> bool:
    """True when `names` is exactly APPLE_NAMES (set and order)."""
    return tuple(names) == APPLE_NAMES


@dataclass(frozen=True)
class ArkitMap:
    """Internal names (any subset of NAMES or Apple spellings, in a model's order) <-> APPLE_NAMES.

    parts (52, k) float64: 1 where internal column j is (half of) Apple name i."""

    names: tuple[str, ...]
    parts: np.ndarray

    @classmethod
    def of(cls, names: Sequence[str]) -> ArkitMap:
        """The map for a model's names; ValueError naming an unknown one."""
        column = {a: i for i, a in enumerate(APPLE_NAMES)}
        parts = np.zeros((len(APPLE_NAMES), len(names)))
        for j, name in enumerate(names):
            apple = to_apple(name)
            if apple not in column:
                raise ValueError(f"{name!r} is not an ARKit blendshape name")
            parts[column[apple], j] = 1.0
        if np.any(parts.sum(0) != 1) or len(set(names)) != len(names):
            raise ValueError("blendshape names repeat")
        return cls(tuple(names), parts)

    def weights_to_apple(self, weights: np.ndarray) -> np.ndarray:
        """(..., k) internal weights -> (..., 52): a split pair's mean; names the model lacks 0."""
        count = self.parts.sum(1)
        return np.asarray(weights, np.float64) @ (self.parts / np.maximum(count, 1)[:, None]).T

    def weights_from_apple(self, weights: np.ndarray) -> np.ndarray:
        """(..., 52) Apple weights -> (..., k): a merged value to both halves (tongueOut dropped)."""
        return np.asarray(weights, np.float64) @ self.parts

    def deltas_to_apple(self, deltas: np.ndarray) -> np.ndarray:
        """(k, n, 3) internal morph-target deltas -> (52, n, 3): a split pair's sum (the whole
        browInnerUp), zero deltas for names the model lacks (tongueOut)."""
        d = np.asarray(deltas)
        # a matrix product (BLAS) rather than einsum's loop: 20x faster on a whole head's targets;
        # the 0/1 parts make each entry a sum of one or two deltas, so the result is the same
        flat = self.parts @ d.reshape(len(d), -1).astype(np.float64)
        return flat.reshape((len(self.parts),) + d.shape[1:]).astype(d.dtype)
