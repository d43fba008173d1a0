"""The builtin pack (468-vertex MediaPipe topology): format, topology, symmetry, expressions, identity."""

from __future__ import annotations

import ast
from collections import Counter

import numpy as np
import pytest
import trimesh

from magicmirror.facemodel import anatomy as an
from magicmirror.facemodel.arkit import NAMES, mirror
from magicmirror.facemodel.library import load_builtin, load_face_model
from magicmirror.facemodel.pack import load_pack, save_pack
from magicmirror.facemodel.regions import REGION_NAMES, region_vertex_sets
from magicmirror.facemodel.symmetry import MIRROR, mirror_error
from magicmirror.settings import get_settings


@pytest.fixture(scope="module")
def model():
    return load_builtin()


@pytest.fixture(scope="module")
def sigma(model):
    return np.asarray(model.meta["mirror_pairing"])


def expr(model, name):
    return model.expression_modes[list(model.expression_names).index(name)].astype(np.float64)


def test_round_trip(model, tmp_path):
    save_pack(model, tmp_path / "p.npz")
    again = load_pack(tmp_path / "p.npz")
    for field in ("neutral", "identity_modes", "expression_modes", "triangles", "uv", "triangle_uv",
                  "landmark_triangles", "landmark_barycentric"):
        np.testing.assert_array_equal(getattr(again, field), getattr(model, field))  # bit-exact: a saved copy
    assert again.expression_names == model.expression_names == NAMES
    assert again.meta == model.meta
    assert load_face_model("builtin") is model


def test_triangles_manifold_and_oriented(model):
    mesh = trimesh.Trimesh(model.neutral, model.triangles, process=False)
    counts = Counter(map(tuple, np.sort(mesh.edges, axis=1)))
    assert max(counts.values()) == 2
    assert mesh.is_winding_consistent
    assert mesh.euler_number == -2  # a disc with three holes: mouth and two eyes
    assert len(mesh.split(only_watertight=False)) == 1
    normals = mesh.face_normals
    assert (normals[:, 2] * mesh.area_faces).sum() / mesh.area > 0.5
    assert len(np.unique(model.triangles)) == 468


def test_triangles_match_published_face_order(model):
    """The published tessellation lists its edges triangle by triangle; our edge-graph faces agree."""
    from magicmirror.assets import model_path

    try:
        source = model_path("face_mesh_connections.py", get_settings().model_dir).read_text()
    except Exception as exc:  # the cache is filled by `magicmirror models fetch`
        pytest.skip(f"model files not fetched: {exc}")
    node = next(n for n in ast.parse(source).body if isinstance(n, ast.Assign)
                and n.targets[0].id == "FACEMESH_TESSELATION")
    pairs = ast.literal_eval(node.value.args[0])
    listed = {tuple(sorted(p[0] for p in pairs[i:i + 3])) for i in range(0, len(pairs), 3)}
    assert set(map(tuple, np.sort(model.triangles, axis=1))) == listed


def test_neutral_scale_and_symmetry(model, sigma):
    v = model.neutral.astype(np.float64)
    assert np.all(sigma[sigma] == np.arange(468))
    assert mirror_error(v, sigma) < 1e-4
    assert v[an.EYE_OUTER_L, 0] > 0 > v[an.EYE_OUTER_R, 0]  # subject's left is +X
    assert int(np.argmax(v[:, 2])) in (1, 4)  # the nose tip points at the viewer
    assert v[an.FOREHEAD_TOP, 1] > v[an.NOSE_TIP, 1] > v[an.CHIN, 1]
    eye_l = v[[an.EYE_OUTER_L, an.EYE_INNER_L]].mean(0)
    eye_r = v[[an.EYE_OUTER_R, an.EYE_INNER_R]].mean(0)
    assert 5.8 < np.linalg.norm(eye_l - eye_r) < 6.8
    width = np.ptp(v[:, 0])
    assert 11.0 < width < 16.0


def test_neutral_mouth_is_closed_and_relaxed(model):
    v = model.neutral
    # closed relaxed lips: MediaPipe's inner-lip points sit a few mm apart there (the astronaut shows
    # her teeth: 0.75 cm before neutralization)
    assert 0.05 < v[an.STOMION_UP, 1] - v[an.STOMION_DOWN, 1] < 0.4
    width = v[an.MOUTH_CORNER_L, 0] - v[an.MOUTH_CORNER_R, 0]
    assert 4.6 < width < 5.8  # adult mouth width ~0.83 x the 6.3 cm inter-ocular distance
    stomion = v[[an.STOMION_UP, an.STOMION_DOWN], 1].mean()
    assert v[an.MOUTH_CORNER_L, 1] < stomion + 0.05


@pytest.mark.parametrize("name", [n for n in NAMES if mirror(n) != n])
def test_left_right_shapes_are_mirror_images(model, sigma, name):
    a, b = expr(model, name), expr(model, mirror(name))
    np.testing.assert_allclose(a, b[sigma] @ MIRROR, atol=1e-6)


@pytest.mark.parametrize("name", [n for n in NAMES if n.endswith("_L")])
def test_left_shapes_move_the_subjects_left(model, name):
    d = np.linalg.norm(expr(model, name), axis=1)
    x = model.neutral[:, 0]
    assert d[x > 0.3].sum() > 2.5 * d[x < -0.3].sum()


def test_jaw_and_mouth_left_move_towards_the_subjects_left(model):
    for name in ("jawLeft", "mouthLeft"):
        d = expr(model, name)
        assert d[:, 0].sum() > 5 * np.abs(d[:, 1:]).sum(axis=0).max()


_REGION_OF = {"eye": ("eyes", "brows", "cheeks"), "brow": ("brows", "forehead", "eyes"),
              "cheek": ("cheeks", "mouth", "jaw", "eyes", "nose"), "nose": ("nose", "cheeks", "mouth"),
              "mouth": ("mouth", "chin", "cheeks", "jaw", "nose"), "jaw": ("mouth", "chin", "jaw", "cheeks")}


@pytest.mark.parametrize("name", NAMES)
def test_each_shape_moves_mainly_its_region(model, name):
    regions = region_vertex_sets(model)
    prefix = next(p for p in _REGION_OF if name.startswith(p))
    inside = np.zeros(468, dtype=bool)
    for r in _REGION_OF[prefix]:
        inside[regions[r]] = True
    energy = np.sum(expr(model, name) ** 2, axis=1)
    assert energy.sum() > 0
    assert energy[inside].sum() > 0.8 * energy.sum()


def test_jaw_open_opens_the_lips(model):
    v0 = model.neutral.astype(np.float64)
    v1 = v0 + expr(model, "jawOpen")
    gap0 = v0[an.STOMION_UP, 1] - v0[an.STOMION_DOWN, 1]
    gap1 = v1[an.STOMION_UP, 1] - v1[an.STOMION_DOWN, 1]
    assert gap1 - gap0 > 1.5
    assert v1[an.CHIN, 1] < v0[an.CHIN, 1] - 1.5 and v1[an.CHIN, 2] < v0[an.CHIN, 2]  # down and back
    assert np.abs(v1[an.NOSE_TIP] - v0[an.NOSE_TIP]).max() < 1e-3
    closed = v1 + expr(model, "mouthClose")
    assert abs(closed[an.STOMION_UP, 1] - closed[an.STOMION_DOWN, 1]) < 0.3 * (gap1 - gap0)


def _aperture(v, side):
    """Mean vertical distance between upper and lower lid (upper interpolated at the lower's x)."""
    up, low = v[side.upper_lid], v[side.lower_lid]
    order = np.argsort(up[:, 0])
    return float(np.mean(np.interp(low[:, 0], up[order, 0], up[order, 1]) - low[:, 1]))


def test_eye_blink_closes_the_eye(model):
    from magicmirror.facemodel.anatomy import build_anatomy
    from magicmirror.facemodel.builtin_generator import load_connections_cached

    a = build_anatomy(
        load_connections_cached(get_settings().model_dir), model.neutral, np.asarray(model.meta["mirror_pairing"])
    )
    v0 = model.neutral.astype(np.float64)
    blink = v0 + expr(model, "eyeBlink_L")
    wide = v0 + expr(model, "eyeWide_L")
    assert _aperture(v0, a.left) > 0.3
    assert _aperture(blink, a.left) < 0.15 * _aperture(v0, a.left)
    assert _aperture(blink, a.right) == pytest.approx(_aperture(v0, a.right), abs=1e-4)
    assert _aperture(wide, a.left) > 1.2 * _aperture(v0, a.left)


def test_mouth_smile_raises_and_widens_the_corner(model):
    v0 = model.neutral.astype(np.float64)
    d = expr(model, "mouthSmile_L")[an.MOUTH_CORNER_L]
    assert d[1] > 0.3 and d[0] > 0.2
    assert np.linalg.norm(expr(model, "mouthSmile_L")[an.MOUTH_CORNER_R]) < 1e-6
    frown = expr(model, "mouthFrown_L")[an.MOUTH_CORNER_L]
    assert frown[1] < -0.3
    assert v0[an.MOUTH_CORNER_L, 0] > 0


def test_identity_modes_give_valid_different_faces(model):
    rng = np.random.default_rng(0)
    n0 = trimesh.Trimesh(model.neutral, model.triangles, process=False).face_normals
    faces = []
    for _ in range(20):
        v = model.shape(identity=rng.normal(size=len(model.identity_modes)))
        n1 = trimesh.Trimesh(v, model.triangles, process=False).face_normals
        assert np.all(np.einsum("ij,ij->i", n0, n1) > 0.2)  # no flipped or folded triangles
        faces.append(v)
    faces = np.stack(faces)
    spread = np.linalg.norm(faces - faces.mean(0), axis=2).mean()
    assert 0.15 < spread < 1.5  # cm: people differ, but stay faces
    assert len(model.meta["identity_names"]) == len(model.identity_modes) >= 30


def test_uv_and_landmark_correspondence(model):
    assert model.uv.min() >= 0 and model.uv.max() <= 1
    tri_uv = model.uv[model.triangle_uv]
    e1, e2 = tri_uv[:, 1] - tri_uv[:, 0], tri_uv[:, 2] - tri_uv[:, 0]
    signed = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert np.all(signed > 0)  # CCW in UV like in 3D from the front: no folds
    np.testing.assert_allclose(model.landmark_vertices(model.neutral), model.neutral, atol=1e-6)


def test_regions_cover_the_named_parts(model):
    regions = region_vertex_sets(model)
    assert set(regions) == set(REGION_NAMES)
    assert all(len(regions[r]) >= 8 for r in REGION_NAMES)
    assert an.NOSE_TIP in regions["nose"] and an.CHIN in regions["chin"]
    assert an.MOUTH_CORNER_L in regions["mouth"] and an.FOREHEAD_TOP in regions["forehead"]


def test_generator_reproduces_the_committed_pack(model):
    """The landmark model on the astronaut gives the pack's neutral to within its drift between CPUs
    (9e-4 cm seen), and the modes authored on the pack's own neutral are the pack's: authored on
    the drifted neutral, a vertex ~1e-3 cm from a region's radius can move in or out (noseSneer, 0.036 cm)."""
    from magicmirror.facemodel.astronaut import astronaut_landmarks
    from magicmirror.facemodel.builtin_generator import (
        canonical_shape,
        generate,
        landmarks_to_model,
        load_connections_cached,
        model_on_neutral,
    )

    conn = load_connections_cached(get_settings().model_dir)
    raw = astronaut_landmarks(get_settings().model_dir)
    fresh = generate(raw, conn)
    np.testing.assert_array_equal(fresh.triangles, model.triangles)
    np.testing.assert_allclose(fresh.neutral, model.neutral, atol=1e-3)
    _, sigma, anatomy = canonical_shape(landmarks_to_model(raw), conn)
    again = model_on_neutral(model.neutral.astype(np.float64), model.triangles, anatomy, sigma, conn,
                             model.meta["neutralization_weights"])
    np.testing.assert_allclose(again.expression_modes, model.expression_modes, atol=1e-5)
    np.testing.assert_allclose(again.identity_modes, model.identity_modes, atol=1e-5)
    assert again.meta["regions"] == model.meta["regions"]


def test_contours_are_the_published_sets_on_the_right_sides(model):
    c = {k: np.asarray(v) for k, v in model.meta["contours"].items()}
    x = model.neutral[:, 0]
    assert (x[c["left_eye"]] > 0).all() and (x[c["right_eye"]] < 0).all()
    assert (x[c["left_brow"]] > 0).all() and (x[c["right_brow"]] < 0).all()
    assert len(c["oval"]) == 36 and len(c["lips"]) == 40


def test_validation_rejects_broken_packs(model):
    from dataclasses import replace

    from magicmirror.errors import InputError

    with pytest.raises(InputError, match="triangle_uv index"):
        replace(model, triangle_uv=model.triangle_uv + len(model.uv)).validate()
    with pytest.raises(InputError, match="sum to 1"):
        replace(model, landmark_barycentric=model.landmark_barycentric * 2).validate()
    with pytest.raises(InputError, match="identity_modes"):
        replace(model, identity_modes=model.identity_modes[:, :10]).validate()
