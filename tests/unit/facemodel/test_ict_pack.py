"""The ICT pack, built from ../shared's ICT-FaceKit Light (skipped when absent): structure and the
registration of the 468 MediaPipe landmarks onto its surface."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from magicmirror.facemodel.arkit import NAMES
from magicmirror.facemodel.library import load_builtin
from magicmirror.facemodel.pack import load_pack, save_pack
from magicmirror.facemodel.regions import REGION_NAMES, region_vertex_sets
from magicmirror.perception.ibug68 import IBUG68_FROM_MESH
from magicmirror.settings import get_settings


@pytest.fixture(scope="module")
def ict():
    from magicmirror.facemodel.ict import build_ict_pack

    src = get_settings().ict_path
    if not src.is_file():
        pytest.skip(f"ICT-FaceKit Light not found at {src} (../shared is absent)")
    return build_ict_pack(src, load_builtin())


def test_structure(ict, tmp_path):
    assert ict.n_vertices == 9409
    assert ict.identity_modes.shape == (100, 9409, 3)
    assert ict.expression_names == NAMES and ict.expression_modes.shape == (53, 9409, 3)
    assert ict.triangle_uv.shape == ict.triangles.shape
    assert 0.0 <= ict.uv.min() and ict.uv.max() <= 1.0
    mesh = trimesh.Trimesh(ict.neutral, ict.triangles, process=False)
    assert mesh.is_winding_consistent and len(mesh.split(only_watertight=False)) == 1
    assert (mesh.face_normals[:, 2] * mesh.area_faces).sum() > 0.3 * mesh.area  # outward, facing +Z
    e = ict.uv[ict.triangle_uv]
    e1, e2 = e[:, 1] - e[:, 0], e[:, 2] - e[:, 0]
    assert (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] > 0).mean() > 0.99  # UVs counter-clockwise too
    save_pack(ict, tmp_path / "ict.npz")
    again = load_pack(tmp_path / "ict.npz")
    np.testing.assert_array_equal(again.landmark_triangles, ict.landmark_triangles)


def test_expressions_keep_their_meaning(ict):
    """jawOpen lowers the chin landmark; eyeBlink_L moves the subject's left (+X) upper lid down."""
    lm0 = ict.landmark_vertices(ict.neutral)
    jaw = ict.landmark_vertices(ict.shape(expression=np.eye(53)[NAMES.index("jawOpen")]))
    assert jaw[152, 1] < lm0[152, 1] - 1.0
    blink = ict.landmark_vertices(ict.shape(expression=np.eye(53)[NAMES.index("eyeBlink_L")]))
    assert blink[386, 1] < lm0[386, 1] - 0.3 and abs(blink[159, 1] - lm0[159, 1]) < 0.05


def test_landmarks_lie_on_the_surface_and_match_ict_68(ict):
    lm = ict.landmark_vertices(ict.neutral).astype(np.float64)
    assert np.allclose(ict.landmark_barycentric.sum(axis=1), 1.0, atol=1e-5)
    assert (ict.landmark_barycentric >= 0).all()
    ict68 = ict.neutral[ict.meta["landmarks68"]]
    err = np.linalg.norm(lm[list(IBUG68_FROM_MESH)] - ict68, axis=1)
    print(f"ICT registration: mean |68 landmark - registered point| = {err.mean():.3f} cm "
          f"(inner 51: {err[17:].mean():.3f} cm)")
    assert err.mean() < 0.6 and err[17:].mean() < 0.35
    assert ict.meta["landmark_registration"]["error68_cm"] == pytest.approx(err.mean(), abs=1e-3)
    # The registered points keep the builtin layout: the subject's left eye is at +X, nose in front.
    assert lm[263, 0] > 0 > lm[33, 0] and lm[1, 2] > lm[263, 2]
    # Neighbouring builtin vertices stay neighbours: edge lengths stay within a factor of the builtin's.
    b = load_builtin()
    edges = trimesh.Trimesh(b.neutral, b.triangles, process=False).edges_unique
    ratio = np.linalg.norm(lm[edges[:, 0]] - lm[edges[:, 1]], axis=1) / np.linalg.norm(
        b.neutral[edges[:, 0]] - b.neutral[edges[:, 1]], axis=1)
    assert np.median(ratio) == pytest.approx(1.0, abs=0.2) and np.percentile(ratio, 99) < 3.0


def test_regions(ict):
    regions = region_vertex_sets(ict)
    assert set(regions) == set(REGION_NAMES)
    nose_tip = int(np.argmax(ict.neutral[:, 2]))
    assert nose_tip in regions["nose"]
    assert all(len(regions[r]) > 100 for r in REGION_NAMES)


def test_builtin_expressions_agree_in_direction_with_ict(ict):
    """An independent check of the authored builtin shapes: at the 468 registered points, each ICT
    expression's displacement points the same way as the builtin's (cosine over all points)."""
    b = load_builtin()
    cos = []
    for k in range(len(NAMES)):
        d_ict = ict.landmark_vertices(ict.expression_modes[k]).ravel()
        d_b = b.expression_modes[k].ravel()
        cos.append(d_ict @ d_b / np.linalg.norm(d_ict) / np.linalg.norm(d_b))
    cos = np.array(cos)
    print(f"cosine builtin vs ICT: median {np.median(cos):.2f}, min {cos.min():.2f} "
          f"({NAMES[int(np.argmin(cos))]})")
    assert cos.min() > 0.0 and np.median(cos) > 0.6
