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


def test_export_paths_match_the_sparse_product(tiny_model):
    from unittest import mock
    h = build_hierarchy(tiny_model.neutral, tiny_model.triangles)
    x = torch.from_numpy(np.random.default_rng(1).normal(size=(h.sizes[0], 1, 6)).astype(np.float32))
    for op, n_in in ((h.laplacians[0], h.sizes[0]), (h.down[0], h.sizes[0])):
        g = Gather(op, n_in)
        ref = g(x)
        with mock.patch("torch.onnx.is_in_onnx_export", return_value=True):
            gathered = g(x)  # neighbour-major gather + weighted sum
            g.prepare_export(10**9)
            dense = g(x)
        assert hasattr(g, "dense")
        np.testing.assert_allclose(gathered.numpy(), ref.numpy(), atol=1e-5)
        np.testing.assert_allclose(dense.numpy(), ref.numpy(), atol=1e-5)


def test_uneven_rows_export_as_width_groups_with_the_same_product():
    """A pooling whose clusters range from 1 to 40 vertices (like the ICT mesh's first level, 2 to
    94) is exported as gathers over rows grouped by width, reordered back: same numbers."""
    from unittest import mock

    from magicmirror.translation.hierarchy import Operator
    from magicmirror.translation.networks import _width_groups
    rng = np.random.default_rng(3)
    n_in, rows, width = 300, 60, 40
    counts = np.where(rng.random(rows) < 0.9, rng.integers(1, 5, rows), rng.integers(5, width + 1, rows))
    index = rng.integers(0, n_in, (rows, width))
    weight = np.where(np.arange(width)[None] < counts[:, None], rng.random((rows, width)), 0.0).astype(np.float32)
    # zeros first in some rows: the grouping must move the non-zero entries to the front
    weight[::7] = weight[::7, ::-1]
    index[::7] = index[::7, ::-1]
    op = Operator(index.astype(np.int64), weight)
    g = Gather(op, n_in)
    x = torch.from_numpy(rng.normal(size=(n_in, 1, 6)).astype(np.float32))
    ref = op.apply(np.moveaxis(x.numpy(), 1, 0))
    assert len(_width_groups(op.index, op.weight).parts) > 1
    with mock.patch("torch.onnx.is_in_onnx_export", return_value=True):
        g.prepare_export(0)
        grouped = g(x)
    assert not hasattr(g, "dense")
    np.testing.assert_allclose(grouped.numpy(), np.moveaxis(ref, 0, 1), atol=1e-5)


def test_whitened_path_is_exact_for_ill_conditioned_weights(tiny_model):
    """The low-variance PCA rows carry weights of hundreds; the product must not lose the small
    code to float32 cancellation."""
    rng = np.random.default_rng(2)
    n = tiny_model.n_vertices
    vae = MeshVAE(build_hierarchy(tiny_model.neutral, tiny_model.triangles), tiny_model.neutral, 1.0,
                  latent=8, channels=(4, 8), k=3)
    q, _ = np.linalg.qr(rng.standard_normal((3 * n, 8)))
    weights = (q.T * np.geomspace(1, 500, 8)[:, None]).astype(np.float32)
    with torch.no_grad():
        vae.enc_skip.weight.copy_(torch.from_numpy(weights))
    # faces far out along the first (weight-1) direction, with a code of about 1 along the last
    coeffs = np.stack([rng.uniform(30, 60, 4), rng.uniform(-0.004, 0.004, 4)], 1)
    x = (tiny_model.neutral + (coeffs @ q[:, [0, 7]].T).reshape(4, n, 3)).astype(np.float32)
    exact = (x.astype(np.float64) - tiny_model.neutral).reshape(4, -1) @ weights.astype(np.float64).T
    with torch.no_grad():
        out = vae.whitened(torch.from_numpy(x)).numpy()
    in_float32 = (x - tiny_model.neutral).reshape(4, -1) @ weights.T
    assert np.abs(out - exact).max() < 2e-5 < 1e-4 < np.abs(in_float32 - exact)[:, 7].max()


def test_a_proxy_level_vae_plus_its_residual_gives_back_the_input():
    """On the proxy level the PCA-initialised VAE reconstructs the pooled shapes exactly; on the
    full mesh its output is smooth, and output + linear residual is the input (what serving adds)."""
    from magicmirror.translation.synthetic import synthetic_face_model

    model = synthetic_face_model(subdivisions=2, n_identity=6, n_expression=2, seed=1)  # 162 -> 41 -> 11
    rng = np.random.default_rng(0)
    coeffs = rng.normal(size=(100, model.identity_modes.shape[0])).astype(np.float32)
    shapes = model.neutral + np.tensordot(coeffs, model.identity_modes, 1)
    mean = shapes.mean(0)
    h = build_hierarchy(model.neutral, model.triangles)
    vae = MeshVAE(h, mean, float(np.sqrt(((shapes - mean) ** 2).mean())), latent=16, channels=(4, 8),
                  k=3, proxy_level=1)
    assert vae.enc_skip.in_features == 3 * h.sizes[1]
    vae.init_linear_paths(shapes)
    vae.eval()
    x = torch.from_numpy(shapes.astype(np.float32))
    with torch.no_grad():
        rec = vae(x)[0].numpy()
        residual = vae.linear_residual(x).numpy()
    pooled = h.down[0].apply(shapes - mean)
    np.testing.assert_allclose(rec - mean, h.up[0].apply(pooled), atol=1e-3)
    np.testing.assert_allclose(rec + residual, shapes, atol=1e-3)
    assert np.abs(residual).max() > 1e-2  # the detail finer than the proxy level is real
