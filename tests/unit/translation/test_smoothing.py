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
    # bit-exact: the first two codes are passed through untouched (nothing to predict from)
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
    np.testing.assert_array_equal(s(np.array([3.0])), [3.0])  # bit-exact: a reset passes the next code through


def test_strength_endpoints_and_range():
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=(4, 10, 3)).astype(np.float32)[:2]
    np.testing.assert_array_equal(apply_strength(x, y, 0.0), x)  # bit-exact: x + 0·(y − x) is x
    np.testing.assert_allclose(apply_strength(x, y, 1.0), y, atol=1e-6)
    np.testing.assert_allclose(apply_strength(x, y, 2.0) - x, 2 * (y - x), atol=1e-5)
    with pytest.raises(InputError):
        apply_strength(x, y, 2.5)


def test_fold_limit_is_where_the_first_triangle_folds(tiny_model):
    from magicmirror.translation.metrics import flipped
    from magicmirror.translation.smoothing import fold_limit
    rng = np.random.default_rng(0)
    x = tiny_model.neutral.astype(np.float64)
    tri = tiny_model.triangles
    assert fold_limit(x, x, tri) == np.inf
    assert fold_limit(x, 2 * x, tri) == np.inf  # a uniform scaling never folds
    y = x + 0.3 * np.ptp(x) * rng.standard_normal(x.shape)
    s = fold_limit(x, y, tri)
    assert 0 < s < 50
    path = lambda t: x + t * (y - x)  # noqa: E731
    assert not flipped(x, path(0.999 * s), tri).any()
    assert flipped(x, path(1.001 * s), tri).any()


def test_strength_above_one_stops_before_a_fold(tiny_model):
    from magicmirror.translation.metrics import flipped
    from magicmirror.translation.smoothing import FOLD_MARGIN, fold_limit
    rng = np.random.default_rng(1)
    x = tiny_model.neutral.astype(np.float32)
    tri = tiny_model.triangles
    y = (x + 0.05 * np.ptp(x) * rng.standard_normal(x.shape)).astype(np.float32)
    limit = fold_limit(x, y, tri, start=1.0)
    assert not flipped(x, y, tri).any() and 1.0 < limit < 1.0 + 1.0 / FOLD_MARGIN  # doubling would fold
    assert flipped(x, apply_strength(x, y, 2.0), tri).any()
    safe = apply_strength(x, y, 2.0, tri)
    assert not flipped(x, safe, tri).any()
    np.testing.assert_allclose(safe, x + (1 + FOLD_MARGIN * (limit - 1)) * (y - x), atol=1e-5)
    for s in (0.0, 0.5, 1.0):  # up to the trained mapping nothing changes (the same arithmetic: bit-exact)
        np.testing.assert_array_equal(apply_strength(x, y, s, tri), apply_strength(x, y, s))


def test_a_fold_of_the_mapping_itself_does_not_freeze_the_strength(tiny_model):
    from magicmirror.translation.metrics import flipped
    x = tiny_model.neutral.astype(np.float32)
    tri = tiny_model.triangles
    y = 1.3 * x  # a uniform exaggeration ...
    v = tri[0, 0]
    y[v] += 3 * (x[tri[0, 1]] + x[tri[0, 2]] - 2 * x[v])  # ... with one vertex pushed across its triangles
    folded = flipped(x, y, tri)
    assert folded.any()
    out = apply_strength(x, y, 2.0, tri)
    used = float(np.linalg.norm(out - x) / np.linalg.norm(y - x))
    assert used > 1.2  # the slider still exaggerates
    np.testing.assert_array_equal(flipped(x, out, tri) & ~folded, False)  # and adds no new fold
