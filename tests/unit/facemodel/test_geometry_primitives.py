"""The geometry the packs are built from, against exact answers on synthetic input: triangles from an
edge graph, mirror pairing and frame, biharmonic fill, closest surface points, similarity, UVs."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from magicmirror.facemodel.deform import Biharmonic
from magicmirror.facemodel.registration import similarity
from magicmirror.facemodel.surface import Surface
from magicmirror.facemodel.symmetry import (
    MIRROR,
    mirror_error,
    mirror_pairing,
    symmetrize,
    symmetry_frame,
)
from magicmirror.facemodel.topology import parse_connections, triangulate_edges
from magicmirror.facemodel.uv import boundary_loops, face_uv


def _cap(subdivisions: int = 2):
    """A spherical cap facing +Z (a disc-topology mesh) as (vertices, faces)."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    keep = sphere.vertices[:, 2] > 0.2
    faces = sphere.faces[keep[sphere.faces].all(axis=1)]
    used, inverse = np.unique(faces, return_inverse=True)
    return sphere.vertices[used], inverse.reshape(-1, 3)


def test_triangles_recovered_from_edges():
    v, f = _cap()
    edges = trimesh.Trimesh(v, f, process=False).edges_unique
    got = triangulate_edges(edges, v, n=len(v))
    assert set(map(tuple, np.sort(got, 1))) == set(map(tuple, np.sort(f, 1)))
    normals = trimesh.Trimesh(v, got, process=False).face_normals
    assert (normals[:, 2] > 0).all()  # consistently oriented, outward = +Z


def test_separating_three_cycle_is_not_a_face():
    """Split an interior face by a centre vertex: its 3-cycle stays in the edge graph but is no face."""
    v, f = _cap()
    mesh = trimesh.Trimesh(v, f, process=False)
    interior = int(np.argmin(np.linalg.norm(mesh.triangles_center - [0, 0, 1], axis=1)))
    a, b, c = f[interior]
    d = len(v)
    v = np.vstack([v, v[[a, b, c]].mean(axis=0) * 1.01])
    split = np.vstack([np.delete(f, interior, axis=0), [[a, b, d], [b, c, d], [c, a, d]]])
    edges = trimesh.Trimesh(v, split, process=False).edges_unique
    got = triangulate_edges(edges, v, n=len(v))
    assert set(map(tuple, np.sort(got, 1))) == set(map(tuple, np.sort(split, 1)))


def test_parse_connections_resolves_unions():
    src = "A = frozenset([(0, 1), (1, 2)])\nB = frozenset([(5, 6)])\nC = frozenset().union(*[A, B])\n"
    conn = parse_connections(src)
    assert conn.vertices("C").tolist() == [0, 1, 2, 5, 6]


def test_mirror_pairing_and_frame_recover_a_posed_symmetric_shape():
    rng = np.random.default_rng(3)
    half = rng.normal(size=(40, 3)) + [2.0, 0, 0]
    mid = rng.normal(size=(6, 3)) * [0, 1, 1]
    shape = np.concatenate([half, half @ MIRROR, mid])
    perm = rng.permutation(len(shape))
    shape = shape[perm]
    angle = 0.2
    rot = trimesh.transformations.rotation_matrix(angle, [0.3, 1, 0.2])[:3, :3]
    posed = shape @ rot.T + [1.0, -2.0, 0.5]
    sigma = mirror_pairing(shape)
    assert mirror_error(shape, sigma) < 1e-9
    r, c = symmetry_frame(posed, sigma, up=(0, 1))
    aligned = (posed - c) @ r.T
    assert mirror_error(aligned, sigma) < 1e-9
    noisy = shape + rng.normal(scale=0.01, size=shape.shape)
    assert mirror_error(symmetrize(noisy, sigma), sigma) < 1e-12


def test_biharmonic_fill_reproduces_linear_fields_on_a_plane():
    from scipy.spatial import Delaunay

    xs, ys = np.meshgrid(np.linspace(0, 1, 9), np.linspace(0, 1, 9))
    v = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(81)])
    f = Delaunay(v[:, :2]).simplices
    field = 2.0 * v[:, :1] - 0.5 * v[:, 1:2] + 1.0
    border = (v[:, 0] < 0.2) | (v[:, 0] > 0.8) | (v[:, 1] < 0.2) | (v[:, 1] > 0.8)
    filled = Biharmonic(v, f).fill(np.where(border[:, None], field, 0.0), border)
    np.testing.assert_allclose(filled, field, atol=1e-9)


def test_closest_points_match_brute_force():
    v, f = _cap(3)
    surf = Surface(v, f)
    rng = np.random.default_rng(0)
    q = rng.normal(size=(60, 3)) * 0.4 + [0, 0, 0.9]
    point, tri, bary = surf.closest(q)
    corners = v[f]
    brute = np.stack([trimesh.triangles.closest_point(corners, np.repeat(p[None], len(f), 0)) for p in q])
    best = np.linalg.norm(brute - q[:, None], axis=2).min(axis=1)
    np.testing.assert_allclose(np.linalg.norm(point - q, axis=1), best, atol=1e-9)
    np.testing.assert_allclose(np.einsum("qc,qcd->qd", bary, corners[tri]), point, atol=1e-9)


def test_similarity_is_exact():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(30, 3))
    rot = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
    dst = 1.7 * src @ rot.T + [3, -1, 2]
    s, r, t = similarity(src, dst)
    assert s == pytest.approx(1.7)
    np.testing.assert_allclose(r, rot, atol=1e-9)
    np.testing.assert_allclose(t, [3, -1, 2], atol=1e-9)


def test_face_uv_has_no_folds_with_holes():
    v, f = _cap(3)
    # punch a hole: drop the triangles around the apex
    apex = int(np.argmax(v[:, 2]))
    ring = np.isin(f, [apex]).any(axis=1)
    used, inverse = np.unique(f[~ring], return_inverse=True)
    v, f = v[used], inverse.reshape(-1, 3)
    assert len(boundary_loops(f)) == 2
    uv = face_uv(v, f)
    assert uv.min() >= 0 and uv.max() <= 1
    t = uv[f]
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    signed = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert (signed > 0).all() or (signed < 0).all()
