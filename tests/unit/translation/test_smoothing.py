import numpy as np
import pytest
from scipy.optimize import minimize

from magicmirror.errors import InputError
from magicmirror.translation.smoothing import LatentSmoother, apply_strength


def test_closed_form_minimises_eq22():
    rng = np.random.default_rng(0)
    codes = rng.normal(size=(5, 7)).astype(np.float32)
    mu = 0.7
    smoother = LatentSmoother(mu)
    out = [smoother(c) for c in codes]
    np.testing.assert_array_equal(out[0], codes[0])
    np.testing.assert_array_equal(out[1], codes[1])
    for k in range(2, 5):
        def energy(z, k=k):
            return mu * np.sum((codes[k - 2] - 2 * codes[k - 1] + z) ** 2) + np.sum((z - codes[k]) ** 2)
        ref = minimize(energy, codes[k].astype(np.float64), method="BFGS", options={"gtol": 1e-10}).x
        np.testing.assert_allclose(out[k], ref, atol=1e-5)


def test_reset_and_paper_weight_is_gentle():
    s = LatentSmoother(1e-3)
    for c in ([0.0], [1.0], [5.0]):
        last = s(np.array(c))
    assert 4.99 < last[0] < 5.0  # pulled slightly towards the prediction 2
    s.reset()
    np.testing.assert_array_equal(s(np.array([3.0])), [3.0])


def test_strength_endpoints_and_range():
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=(4, 10, 3)).astype(np.float32)[:2]
    np.testing.assert_array_equal(apply_strength(x, y, 0.0), x)
    np.testing.assert_allclose(apply_strength(x, y, 1.0), y, atol=1e-6)
    np.testing.assert_allclose(apply_strength(x, y, 2.0) - x, 2 * (y - x), atol=1e-5)
    with pytest.raises(InputError):
        apply_strength(x, y, 2.5)
