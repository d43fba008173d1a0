import numpy as np

from magicmirror.reconstruction.deformation_transfer import (
    deformation_gradients,
    transfer_expressions,
)
from magicmirror.settings import get_settings


def _gradient_error(neutral_s, deformed_s, neutral_t, deformed_t, triangles):
    Qs = deformation_gradients(neutral_s, deformed_s, triangles)
    Qt = deformation_gradients(neutral_t, deformed_t, triangles)
    # root mean square over triangles and expressions: the energy deformation transfer minimizes
    rms = lambda x: float(np.sqrt((np.linalg.norm(x, axis=(-2, -1)) ** 2).mean()))  # noqa: E731
    return rms(Qt - Qs), rms(Qs - np.eye(3))


def test_transfer_onto_template_reproduces_every_expression(builtin):
    neutral = builtin.neutral.astype(np.float64)
    out = transfer_expressions(neutral, builtin.expression_modes, neutral, builtin.triangles)
    assert out.shape == builtin.expression_modes.shape
    err = np.abs(out - builtin.expression_modes).max(axis=(1, 2))
    assert err.max() < 1e-5, f"worst expression off by {err.max():.2e} cm"


def test_uniform_scale_target_keeps_gradients_exactly(builtin):
    neutral = builtin.neutral.astype(np.float64)
    target = 1.3 * neutral + np.array([1.0, -2.0, 0.5])
    ex = builtin.expression_modes[[26, 45, 10]].astype(np.float64)  # jawOpen, mouthSmile_L, eyeBlink_L
    out = transfer_expressions(neutral, ex, target, builtin.triangles)
    np.testing.assert_allclose(out, 1.3 * ex, atol=1e-4)
    g_err, g_scale = _gradient_error(neutral, neutral + ex, target, target + out, builtin.triangles)
    assert g_err < 1e-6 * max(g_scale, 1.0)


def test_scaled_sheared_target_matches_gradients_within_tolerance(builtin):
    """A sheared target cannot take the source's gradients exactly (its triangles are not similar to
    the source's); the stated tolerance: RMS ‖T − Q‖_F at most 15% of the expressions' RMS
    ‖Q − I‖_F, and no worse than copying the source deltas (which is a feasible point of the same
    least-squares problem)."""
    neutral = builtin.neutral.astype(np.float64)
    A = np.array([[1.15, 0.2, 0.0], [0.0, 0.9, 0.1], [0.0, 0.0, 1.1]])
    target = neutral @ A.T
    ex = builtin.expression_modes.astype(np.float64)
    moving = np.abs(ex).max(axis=(1, 2)) > 1e-3
    out = transfer_expressions(neutral, ex[moving], target, builtin.triangles)
    err, scale = _gradient_error(neutral, neutral + ex[moving], target, target + out, builtin.triangles)
    naive, _ = _gradient_error(neutral, neutral + ex[moving], target, target + ex[moving], builtin.triangles)
    assert err <= 0.15 * scale, (err, scale)
    assert err < 0.9 * naive, (err, naive)


def test_zero_expression_transfers_to_zero(builtin):
    neutral = builtin.neutral.astype(np.float64)
    out = transfer_expressions(neutral, np.zeros((1,) + neutral.shape), neutral * 1.1, builtin.triangles)
    assert np.abs(out).max() < 1e-6


def test_ict_template_onto_itself(tmp_path_factory):
    """The same on the 9,409-vertex ICT face when the ICT source is present (built at set-up)."""
    import pytest

    from magicmirror.errors import InputError
    from magicmirror.facemodel.library import load_face_model

    try:
        ict = load_face_model("ict", get_settings().ict_files())
    except InputError as exc:
        pytest.skip(f"ICT-FaceKit not available: {exc}")
    neutral = ict.neutral.astype(np.float64)
    out = transfer_expressions(neutral, ict.expression_modes, neutral, ict.triangles)
    assert np.abs(out - ict.expression_modes).max() < 1e-5
