"""blendshapes.npz round trip, and clear InputErrors for missing, damaged or inconsistent files."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes, save_blendshapes


def _model(n=5, k=2) -> BlendshapeModel:
    rng = np.random.default_rng(0)
    return BlendshapeModel(
        b0=rng.standard_normal((n, 3)).astype(np.float32),
        deltas=rng.standard_normal((k, n, 3)).astype(np.float32),
        names=("jawOpen", "eyeBlink_L")[:k], triangles=np.array([[0, 1, 2], [2, 3, 4]], np.int32),
        landmark_triangles=np.zeros(468, np.int32),
        landmark_barycentric=np.tile(np.float32([1, 0, 0]), (468, 1)),
        albedo=np.ones(n, np.float32), face_model="toy")


def test_round_trip_and_evaluate(tmp_path):
    m = _model()
    save_blendshapes(m, tmp_path / "b.npz")
    back = load_blendshapes(tmp_path / "b.npz")
    assert back.names == m.names and back.face_model == "toy"
    np.testing.assert_array_equal(back.deltas, m.deltas)  # bit-exact: a saved and loaded copy
    w = np.array([0.5, 0.25])
    np.testing.assert_allclose(back.evaluate(w), m.b0 + 0.5 * m.deltas[0] + 0.25 * m.deltas[1], atol=1e-6)
    np.testing.assert_allclose(back.landmarks(back.b0)[0], m.b0[0], atol=1e-6)


@pytest.mark.parametrize("damage", ["missing", "truncated", "garbage"])
def test_damaged_files_are_input_errors(tmp_path, damage):
    path = tmp_path / "b.npz"
    if damage != "missing":
        save_blendshapes(_model(), path)
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2] if damage == "truncated" else b"PK\x03\x04" + b"x" * 100)
    with pytest.raises(InputError, match="b.npz"):
        load_blendshapes(path)


def test_inconsistent_shapes_are_refused(tmp_path):
    m = _model()
    bad = BlendshapeModel(m.b0, m.deltas[:, :3], m.names, m.triangles, m.landmark_triangles,
                          m.landmark_barycentric, m.albedo, m.face_model)
    save_blendshapes(bad, tmp_path / "b.npz")
    with pytest.raises(InputError, match="inconsistent"):
        load_blendshapes(tmp_path / "b.npz")
