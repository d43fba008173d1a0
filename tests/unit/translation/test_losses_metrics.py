import numpy as np
import pytest

from magicmirror.translation.metrics import (
    angle_correlation,
    exaggeration_ratio,
    expression_change_correlation,
    identity_consistency,
)

torch = pytest.importorskip("torch")
from magicmirror.translation import losses as L  # noqa: E402


def test_contrastive_cosine_pairs():
    z = torch.tensor([[1.0, 0.0], [2.0, 0.0], [0.0, 1.0]])
    # same-identity pair at distance 0, the others orthogonal (distance 1 ≥ τ): no loss.
    assert float(L.contrastive_cosine(z, torch.tensor([0, 0, 1]), tau=0.5)) == pytest.approx(0.0)
    # all one identity: the two orthogonal pairs cost their cosine distance 1 each, over 3 pairs.
    assert float(L.contrastive_cosine(z, torch.tensor([0, 0, 0]), tau=0.5)) == pytest.approx(2 / 3)
    # different identities with identical direction: margin τ each.
    assert float(L.contrastive_cosine(z[:2], torch.tensor([0, 1]), tau=0.5)) == pytest.approx(0.5)


def test_kl_and_identity_loss():
    assert float(L.kl_divergence(torch.zeros(3, 4), torch.zeros(3, 4))) == pytest.approx(0.0)
    assert float(L.kl_divergence(torch.ones(3, 4), torch.zeros(3, 4))) == pytest.approx(2.0)
    clf = torch.nn.Linear(2, 2, bias=False)
    clf.weight.data = torch.eye(2) * 50
    f = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    centres = f.clone()
    assert float(L.identity_loss(f, torch.tensor([0, 1]), clf, centres, 0.1)) < 1e-6
    assert float(L.identity_loss(f, torch.tensor([1, 0]), clf, centres[[1, 0]], 0.1)) > 10


def test_metrics_on_constructed_features():
    rng = np.random.default_rng(0)
    people = rng.normal(size=(4, 1, 32))
    feats = people + 0.01 * rng.normal(size=(4, 5, 32))
    r = identity_consistency(feats)
    assert r["within_mean"] > 0.99 and abs(r["across_mean"]) < 0.5
    theta = rng.uniform(1, 3, size=(10, 52))
    assert angle_correlation(theta, theta) == pytest.approx(1.0)
    assert angle_correlation(theta, 2 * theta + 1) == pytest.approx(1.0)
    assert angle_correlation(theta, rng.permutation(theta.T).T) < 0.5
    person = np.repeat(np.arange(2), 5)
    neutral = np.tile([True, False, False, False, False], 2)
    assert expression_change_correlation(theta, theta + 0.3 * (person[:, None] == 1), person, neutral) == pytest.approx(
        1.0
    )
    mean = np.zeros((6, 3))
    v = rng.normal(size=(3, 6, 3))
    assert exaggeration_ratio(v, 1.7 * v, mean) == pytest.approx(1.7)


def test_within_identity_changes_ignore_what_a_person_keeps():
    rng = np.random.default_rng(0)
    labels = torch.tensor([0, 0, 0, 1, 1, 2, 2, 2])
    theta_in = torch.from_numpy(rng.normal(size=(8, 6)))
    offset = torch.from_numpy(rng.normal(size=(3, 6)))[labels]  # a per-person shift: identity
    d = L.within_identity(theta_in, labels)
    for k in range(3):
        assert torch.allclose(d[labels == k].sum(0), torch.zeros(6, dtype=d.dtype), atol=1e-12)
    assert float(L.angle_change_loss(theta_in + offset, theta_in, labels)) < 1e-20
    assert float(L.angle_change_loss(1.5 * theta_in, theta_in, labels)) > 0.1


def test_off_subspace_loss_is_zero_only_for_changes_inside_the_basis():
    rng = np.random.default_rng(1)
    q, _ = np.linalg.qr(rng.normal(size=(10, 10)))
    basis = torch.from_numpy(q[:, :3])
    labels = torch.tensor([0, 0, 1, 1, 1])
    person = torch.from_numpy(rng.normal(size=(2, 10)))[labels]  # anything, per person
    inside = person + torch.from_numpy(rng.normal(size=(5, 3))) @ basis.T
    outside = person + torch.from_numpy(rng.normal(size=(5, 2)) @ q[:, 5:7].T)
    assert float(L.off_subspace_loss(inside, labels, basis)) < 1e-20
    assert float(L.off_subspace_loss(outside, labels, basis)) > 0.1
