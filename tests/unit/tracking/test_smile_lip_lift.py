"""The driver model's smiles lift the upper lip too (calibration.smile_with_lip_lift), on their own side."""

from __future__ import annotations

import numpy as np

from magicmirror.facemodel import load_builtin
from magicmirror.tracking.calibration import blendshapes_from_face_model, smile_with_lip_lift

UPPER_LIP_CENTRE, LOWER_LIP_CENTRE, CORNER_L, UPPER_LIP_L, UPPER_LIP_R = 0, 17, 291, 267, 37


def _landmark_lift(model, name: str) -> np.ndarray:
    """(468,) model-frame y displacement (cm) of the landmarks under shape `name` at weight 1."""
    return model.landmarks(model.deltas[list(model.names).index(name)].astype(np.float64))[:, 1]


def test_the_smiles_lift_the_upper_lip_on_their_side():
    face = load_builtin()
    plain, lifted = blendshapes_from_face_model(face), blendshapes_from_face_model(face, smile_lip_lift=0.5)
    shrug = _landmark_lift(plain, "mouthShrugUpper")
    before, after = _landmark_lift(plain, "mouthSmile_L"), _landmark_lift(lifted, "mouthSmile_L")
    # the pack's smile leaves the lip centre still; the lifted one raises it by a quarter of the
    # shrug (half of it, shared half and half by the two sides at the midline)
    assert abs(before[UPPER_LIP_CENTRE]) < 1e-4
    assert np.isclose(after[UPPER_LIP_CENTRE], 0.25 * shrug[UPPER_LIP_CENTRE], rtol=0.05)
    assert after[UPPER_LIP_L] > after[UPPER_LIP_CENTRE] > after[UPPER_LIP_R] > 0
    both = after + _landmark_lift(lifted, "mouthSmile_R") - before - _landmark_lift(plain, "mouthSmile_R")
    assert np.allclose(both, 0.5 * shrug, atol=1e-4)
    # the corners and the lower lip move as before, and no other shape changes
    assert np.isclose(after[CORNER_L], before[CORNER_L], atol=1e-3)
    assert np.isclose(after[LOWER_LIP_CENTRE], before[LOWER_LIP_CENTRE], atol=1e-3)
    others = [i for i, n in enumerate(plain.names) if not n.startswith("mouthSmile")]
    assert np.array_equal(plain.deltas[others], lifted.deltas[others])


def test_without_the_shapes_it_names_the_basis_is_unchanged():
    deltas = np.ones((2, 4, 3), np.float32)
    out = smile_with_lip_lift(deltas, ("mouthSmile_L", "mouthSmile_R"), np.zeros(4), 0.5)
    assert out is deltas
