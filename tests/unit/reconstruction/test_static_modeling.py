"""reconstruct() end to end on synthetic renders: a face with detail the identity modes cannot express,
a random texture, four known cameras, landmarks with 3 px noise."""

import cv2
import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.reconstruction.coarse_fit import FRONTAL, fit_coarse, intrinsics
from magicmirror.reconstruction.mesh_ops import vertex_normals
from magicmirror.reconstruction.static_modeling import reconstruct
from magicmirror.texture.render import render


def _surface_rms(v, truth, truth_normals):
    """RMS distance to the true surface (tangent plane of the nearest true vertex) after similarity
    alignment (the reconstruction's frame is free up to a similarity)."""
    a, b = v - v.mean(0), truth - truth.mean(0)
    u, s, vt = np.linalg.svd(a.T @ b)
    d = np.diag([1, 1, np.sign(np.linalg.det(u @ vt))])
    aligned = (s * np.diag(d)).sum() / (a ** 2).sum() * a @ (u @ d @ vt) + truth.mean(0)
    _, nn = cKDTree(truth).query(aligned)
    return float(np.sqrt((np.einsum("nd,nd->n", aligned - truth[nn], truth_normals[nn]) ** 2).mean()))


@pytest.fixture(scope="module")
def scene(builtin):
    rng = np.random.default_rng(3)
    alpha = np.zeros(builtin.identity_modes.shape[0])
    alpha[:12] = rng.normal(size=12)
    truth = builtin.shape(identity=alpha).astype(np.float64)
    field = np.zeros(len(truth))
    for _ in range(30):  # bumps 1 cm wide along the normals: detail outside the identity modes
        c = truth[rng.integers(len(truth))]
        field += 0.3 * rng.normal() * np.exp(-((truth - c) ** 2).sum(1) / 2.0)
    truth += field[:, None] * vertex_normals(truth, builtin.triangles)
    texture = cv2.normalize(cv2.GaussianBlur((rng.random((512, 512, 3)) * 255).astype(np.uint8), (0, 0), 3),
                            None, 0, 255, cv2.NORM_MINMAX)
    cams = [
        ViewCamera(
            intrinsics(1.3, 640, 640),
            FRONTAL @ Rotation.from_euler("YX", [yaw, 5], degrees=True).as_matrix(),
            np.array([0.2, -0.4, 40.0]),
            640,
            640,
        )
        for yaw in (-35, -12, 10, 30)
    ]
    images = [render(truth, builtin.triangles, builtin.uv, builtin.triangle_uv, texture, c, shading=False)[0]
              for c in cams]
    L = builtin.landmark_vertices(truth)
    lms = [np.concatenate([c.project(L)[0] + rng.normal(scale=3.0, size=(468, 2)), np.zeros((468, 1))], 1)
           for c in cams]
    return truth, cams, images, lms


def test_refinement_recovers_detail_the_coarse_fit_misses(builtin, scene):
    truth, cams, images, lms = scene
    result = reconstruct(images, lms, ["a", "b", "c", "d"], builtin)
    coarse = fit_coarse(builtin, lms, [(640, 640)] * 4)
    normals = vertex_normals(truth, builtin.triangles)
    before, after = _surface_rms(coarse.vertices, truth, normals), _surface_rms(result.b0, truth, normals)
    assert result.refined and not result.warnings
    assert after < 0.75 * before, (before, after)
    assert result.photo_consistency_after > result.photo_consistency_before
    assert result.reprojection_error_iod_after < result.reprojection_error_iod_before
    assert abs(result.focal_factor - 1.3) < 0.1
    assert result.deltas.shape == builtin.expression_modes.shape and np.isfinite(result.deltas).all()
    assert 0 < result.albedo.min() and result.albedo.max() <= 1.0
