import numpy as np
import pytest

from magicmirror.formats.glb_animation import animated_glb, sequence_basis


def _frames(model, count=24):
    t = np.linspace(0, 2 * np.pi, count)
    return (model.neutral + np.sin(t)[:, None, None] * model.expression_modes[0]
            + np.cos(t)[:, None, None] ** 2 * model.expression_modes[1]).astype(np.float32)


def test_sequence_basis_reconstructs_within_tolerance(tiny_model):
    frames = _frames(tiny_model)
    mean, targets, weights = sequence_basis(frames, tolerance_cm=1e-3)
    assert len(targets) <= 3  # two modes (+ rounding)
    np.testing.assert_allclose(mean + np.tensordot(weights, targets, 1), frames, atol=1e-3)


def test_animated_glb_round_trip(tiny_model, tmp_path, parse_glb):
    frames = _frames(tiny_model)
    blob = animated_glb(frames, tiny_model.triangles, fps=24.0)
    doc, acc = parse_glb(blob)
    prim = doc["meshes"][0]["primitives"][0]
    base = acc(prim["attributes"]["POSITION"])
    targets = np.stack([acc(t["POSITION"]) for t in prim["targets"]])
    sampler = doc["animations"][0]["samplers"][0]
    times, w = acc(sampler["input"]).ravel(), acc(sampler["output"]).reshape(len(frames), len(targets))
    np.testing.assert_allclose(times, np.arange(24) / 24.0, atol=1e-6)
    rebuilt = (base + np.tensordot(w, targets, 1)) * 100  # metres -> cm
    np.testing.assert_allclose(rebuilt, frames, atol=0.01)
    path = tmp_path / "a.glb"
    path.write_bytes(blob)
    from magicmirror.formats.gltf_validation import validate_gltf, validator_available
    if validator_available():
        assert validate_gltf(path)["issues"]["numErrors"] == 0


def test_rejects_bad_frames(tiny_model):
    with pytest.raises(ValueError):
        animated_glb(np.zeros((0, tiny_model.n_vertices, 3)), tiny_model.triangles, fps=30)
