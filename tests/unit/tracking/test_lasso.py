import numpy as np
import pytest
from scipy.optimize import minimize

from magicmirror.tracking.lasso import box_lasso


def reference(G, b, lam):
    """The same problem by a general bound-constrained solver."""
    f = lambda w: 0.5 * w @ G @ w - b @ w + lam * w.sum()  # noqa: E731
    g = lambda w: G @ w - b + lam  # noqa: E731
    res = minimize(f, np.zeros(len(b)), jac=g, bounds=[(0, 1)] * len(b), method="L-BFGS-B",
                   options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10000})
    return res.x


@pytest.mark.parametrize("seed", range(5))
def test_matches_bound_constrained_reference(seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(120, 20))
    truth = np.where(rng.random(20) < 0.3, rng.uniform(0.2, 1.5, 20), 0.0)
    y = A @ truth + 0.1 * rng.normal(size=120)
    G, b = A.T @ A, A.T @ y
    w, sweeps = box_lasso(G, b, 3.0, np.zeros(20), max_sweeps=2000, tol=1e-10)
    assert np.abs(w - reference(G, b, 3.0)).max() < 1e-4
    assert w.min() >= 0 and w.max() <= 1
    assert (w == 1).any()  # some true weights exceed 1: the box is active
    assert sweeps < 2000


def test_warm_start_from_the_solution_stops_at_once():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(60, 10))
    G, b = A.T @ A, A.T @ rng.normal(size=60)
    w, _ = box_lasso(G, b, 1.0, np.zeros(10), max_sweeps=1000, tol=1e-12)
    w2, sweeps = box_lasso(G, b, 1.0, w, max_sweeps=1000, tol=1e-8)
    assert sweeps == 1 and np.allclose(w, w2)


def test_large_penalty_gives_zero_and_zero_penalty_gives_least_squares():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(50, 6))
    truth = rng.uniform(0.1, 0.9, 6)
    G, b = A.T @ A, A.T @ (A @ truth)
    assert not box_lasso(G, b, 1e6, np.full(6, 0.5))[0].any()
    w, _ = box_lasso(G, b, 0.0, np.zeros(6), max_sweeps=5000, tol=1e-12)
    assert np.allclose(w, truth, atol=1e-6)
