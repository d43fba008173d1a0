"""Identity anchoring: the expression basis of labelled codes and the projection onto it."""

import numpy as np

from magicmirror.translation.anchoring import anchor, expression_basis


def _codes(rng, people=30, expressions=8, d=20, r=4):
    """Codes = identity part (any direction) + expression part in a known r-dim subspace."""
    q, _ = np.linalg.qr(rng.standard_normal((d, d)))
    expr_dirs = q[:, :r]
    ident = rng.standard_normal((people, d)) * 3
    w = rng.standard_normal((people, expressions, r))
    codes = ident[:, None] + w @ expr_dirs.T
    return codes.reshape(-1, d), np.repeat(np.arange(people), expressions), expr_dirs


def test_basis_spans_the_within_identity_variation():
    rng = np.random.default_rng(0)
    codes, labels, expr_dirs = _codes(rng)
    basis = expression_basis(codes, labels)
    assert basis.shape == (20, 4)
    np.testing.assert_allclose(basis.T @ basis, np.eye(4), atol=1e-5)
    # same subspace: projecting the true directions onto the basis keeps them whole
    np.testing.assert_allclose(np.linalg.norm(basis.T @ expr_dirs, axis=0), 1.0, atol=1e-5)


def test_anchor_keeps_expression_and_drops_identity_drift():
    rng = np.random.default_rng(1)
    codes, labels, expr_dirs = _codes(rng)
    basis = expression_basis(codes, labels)
    neutral = codes[0]
    expression = expr_dirs @ np.array([1.0, -2.0, 0.5, 0.0])
    drift = rng.standard_normal(20)
    drift -= expr_dirs @ (expr_dirs.T @ drift)  # orthogonal to every expression direction
    out = anchor((neutral + expression + drift)[None], neutral, basis)[0]
    np.testing.assert_allclose(out, neutral + expression, atol=1e-4)
    np.testing.assert_allclose(anchor(neutral[None], neutral, basis)[0], neutral, atol=1e-6)
    # a projection: anchoring twice changes nothing
    np.testing.assert_allclose(anchor(out[None], neutral, basis)[0], out, atol=1e-5)


def test_energy_threshold_limits_the_rank():
    rng = np.random.default_rng(2)
    codes, labels, _ = _codes(rng)
    noisy = codes + 1e-3 * rng.standard_normal(codes.shape)
    assert expression_basis(noisy, labels, energy=0.999).shape[1] == 4
    assert expression_basis(noisy, labels, energy=1.0).shape[1] > 4
