import numpy as np
import pytest

torch = pytest.importorskip("torch")

from magicmirror.translation.hierarchy import build_hierarchy  # noqa: E402
from magicmirror.translation.networks import Gather, MeshVAE  # noqa: E402


def test_sparse_and_gather_paths_match_the_reference(tiny_model):
    h = build_hierarchy(tiny_model.neutral, tiny_model.triangles)
    x = np.random.default_rng(0).normal(size=(h.sizes[0], 4, 5)).astype(np.float32)  # (n, batch, c)
    for op, n_in in ((h.laplacians[0], h.sizes[0]), (h.down[0], h.sizes[0])):
        g = Gather(op, n_in)
        ref = op.apply(np.moveaxis(x, 1, 0))  # (batch, rows, c)
        np.testing.assert_allclose(g(torch.from_numpy(x)).numpy(), np.moveaxis(ref, 0, 1), atol=1e-5)


def test_pca_initialised_vae_reconstructs_a_linear_shape_space(tiny_model):
    rng = np.random.default_rng(0)
    coeffs = rng.normal(size=(200, tiny_model.identity_modes.shape[0])).astype(np.float32)
    shapes = tiny_model.neutral + np.tensordot(coeffs, tiny_model.identity_modes, 1)
    mean = shapes.mean(0)
    vae = MeshVAE(build_hierarchy(tiny_model.neutral, tiny_model.triangles), mean,
                  float(np.sqrt(((shapes - mean) ** 2).mean())), latent=16, channels=(4, 8), k=3)
    vae.init_linear_paths(shapes)
    vae.eval()
    with torch.no_grad():
        rec = vae(torch.from_numpy(shapes))[0].numpy()
        mu, logvar = vae.encode(torch.from_numpy(shapes))
    assert np.abs(rec - shapes).max() < 1e-3
    # whitened: the codes of the six modes have unit variance, the rest are zero
    std = mu.numpy().std(0)
    np.testing.assert_allclose(std[:6], 1.0, atol=0.05)
    assert np.all(std[6:] < 1e-3) and float(logvar.max()) < -7
