"""ONNX serving against the PyTorch networks, per-session smoothing, the shipped builtin weights."""

import sys

import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.translation.serving import PACKAGED, Translator


def test_onnx_matches_pytorch(tiny_trained):
    """The issue's figure: ONNX and PyTorch outputs agree to 1e-4 cm, on every held-out shape."""
    torch = pytest.importorskip("torch")
    trained, data, weights = tiny_trained
    x = data.regular_test.vertices
    with torch.no_grad():
        code = trained.g(trained.vae_x.encode(torch.from_numpy(x))[0].clamp(-3, 3))
        residual = trained.vae_x.linear_residual(torch.from_numpy(x)).numpy()
        ref = trained.vae_y.decode(code).numpy() + residual
    t = Translator.create("synthetic", weights)
    np.testing.assert_allclose(t.encode(x), code.numpy(), atol=1e-4)
    np.testing.assert_allclose(t.translate_batch(x), ref, atol=1e-4)
    # training shapes lie in the X VAE's linear span: next to no residual
    with torch.no_grad():
        train_res = trained.vae_x.linear_residual(torch.from_numpy(data.regular.vertices)).numpy()
    spread = np.abs(data.regular.vertices - data.regular.vertices.mean(0)).max()
    assert np.abs(train_res).max() < 0.05 * spread < np.abs(residual).max()


def test_session_state_and_strength(tiny_trained):
    _, data, weights = tiny_trained
    seq = data.regular_test.vertices[:5]
    a, b = Translator.create("synthetic", weights), Translator.create("synthetic", weights)
    out_a = [a.translate(v) for v in seq]
    out_b = [b.translate(v) for v in seq[:2]]
    np.testing.assert_allclose(out_a[1], out_b[1], atol=1e-5)  # independent sessions, to 1e-5 cm
    plain = a.translate_batch(seq)
    np.testing.assert_allclose(out_a[0], plain[0], atol=1e-5)  # first frame is not smoothed
    a.reset()
    np.testing.assert_allclose(a.translate(seq[0], strength=0.0), seq[0], atol=1e-6)
    with pytest.raises(InputError):
        a.translate(seq[0][:-1])
    with pytest.raises(InputError):
        Translator.create("builtin", weights)  # weights are for another face model


def test_anchoring_to_the_session_neutral(tiny_trained):
    _, data, weights = tiny_trained
    test = data.regular_test
    person = test.vertices[test.identity == 0]
    assert not np.any(test.expression[test.identity == 0][0])  # row 0: the neutral face
    with np.load(weights / "serving.npz") as z:
        basis = z["expression_basis"]
    assert basis.shape[0] == 24 and 0 < basis.shape[1] < 24
    t = Translator.create("synthetic", weights)
    free_codes, free = t.encode(person), t.translate_batch(person)
    t.set_neutral(person[0])
    codes, anchored = t.encode(person), t.translate_batch(person)
    np.testing.assert_allclose(anchored[0], free[0], atol=1e-5)  # the neutral face itself is unchanged
    d = codes - codes[0]
    np.testing.assert_allclose(d - (d @ basis) @ basis.T, 0.0, atol=1e-4)  # only expression moves
    np.testing.assert_allclose(d @ basis, (free_codes - free_codes[0]) @ basis, atol=1e-4)  # all of it
    assert np.abs(anchored[1:] - free[1:]).max() > 1e-3  # the identity drift is gone
    # One frame and the same frame inside a batch take different SIMD/threading paths in ONNX Runtime
    # (measured: last-bit differences on an AMD EPYC host), so the property is equality to 1e-5 cm.
    same = Translator.create("synthetic", weights, neutral=person[0])
    np.testing.assert_allclose(same.translate_batch(person), anchored, atol=1e-5)
    np.testing.assert_allclose(same.translate(person[1]), anchored[1], atol=1e-5)  # live path, first frame
    t.set_neutral(None)
    np.testing.assert_allclose(t.translate_batch(person), free, atol=1e-5)


def test_serving_does_not_import_torch():
    import subprocess
    code = ("import sys; from magicmirror.translation import Translator, caricature_avatar; "
            "sys.exit(1 if 'torch' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


@pytest.mark.skipif(not (PACKAGED / "builtin" / "meta.json").is_file(), reason="builtin weights not trained yet")
def test_shipped_builtin_weights_translate_the_builtin_face():
    from magicmirror.facemodel import load_builtin
    model = load_builtin()
    t = Translator.create("builtin")
    assert t.n_vertices == model.n_vertices
    x = model.shape(identity=np.full(model.identity_modes.shape[0], 0.5, np.float32))
    y = t.translate(x)
    assert y.shape == x.shape and np.all(np.isfinite(y))
    rms = lambda v: np.sqrt(((v - model.neutral) ** 2).sum(-1).mean())  # noqa: E731
    assert rms(y) > rms(x)  # a caricature is farther from the mean face


def test_proxy_level_exports_match_pytorch(tmp_path):
    """A mesh the networks run on a coarser level of (ICT's case): the graphs stop on the proxy
    level, serving up-samples their outputs, and the result is PyTorch's to 1e-4 cm."""
    torch = pytest.importorskip("torch")
    from magicmirror.translation.data import DomainSet
    from magicmirror.translation.export import export_models
    from magicmirror.translation.hierarchy import build_hierarchy
    from magicmirror.translation.networks import IdentityHead, LatentMap, MeshVAE
    from magicmirror.translation.synthetic import synthetic_face_model

    torch.manual_seed(0)
    model = synthetic_face_model(subdivisions=2, n_identity=6, n_expression=2, seed=1)  # 162 -> 41 -> 11
    rng = np.random.default_rng(0)
    shapes = (model.neutral + np.tensordot(rng.normal(size=(40, 6)), model.identity_modes, 1)).astype(np.float32)
    h = build_hierarchy(model.neutral, model.triangles)
    vaes = []
    for latent, mean in ((8, shapes.mean(0)), (12, 1.1 * shapes.mean(0))):
        vae = MeshVAE(h, mean, float(shapes.std()), latent=latent, channels=(4, 8), k=3, proxy_level=1)
        vae.init_linear_paths(shapes)
        with torch.no_grad():  # a non-zero convolution path, as after training
            for layer in (vae.fc_mu, vae.out_conv.linear):
                layer.weight.normal_(0, 0.05)
        vaes.append(vae.eval())
    vae_x, vae_y = vaes
    g = LatentMap(8, 12).eval()
    expr = DomainSet(shapes[:12], np.repeat(np.arange(3), 4).astype(np.int32), np.zeros((12, 2), np.float32))
    export_models(tmp_path, vae_x, vae_y, IdentityHead(12, 3).eval(), g, model.triangles,
                  {"face_model": model.name, "mu_smo": 1e-3}, expr)
    x = shapes[30:36]
    with torch.no_grad():
        code = g(vae_x.encode(torch.from_numpy(x))[0].clamp(-3, 3))
        ref = (vae_y.decode(code) + vae_x.linear_residual(torch.from_numpy(x))).numpy()
    t = Translator.create(model.name, tmp_path)
    assert t.meta["proxy_outputs"] and t._encoder.get_outputs()[1].shape == [1, h.sizes[1], 3]
    assert np.abs(ref - x).max() > 0.05  # the mapping moves the shapes
    np.testing.assert_allclose(t.translate_batch(x, 1.0), ref, atol=1e-4)
    t.shape_style = None  # no styles were written: the trained mapping's own caricature
    np.testing.assert_allclose(t.translate(x[0], 1.0), ref[0], atol=1e-4)  # the per-frame path
