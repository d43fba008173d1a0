"""A small synthetic FaceModel (a flattened sphere with smooth random modes) for tests and for
developing the translation stack without a real pack. Deterministic for a seed."""

from __future__ import annotations

import numpy as np
import trimesh

from magicmirror.facemodel.arkit import NAMES
from magicmirror.facemodel.pack import FaceModel


def _smooth_field(points: np.ndarray, rng: np.random.Generator, bumps: int, radius: float,
                  amplitude: float) -> np.ndarray:
    """(n, 3) smooth displacement: a sum of Gaussian bumps with random 3D directions."""
    centres = points[rng.integers(0, len(points), bumps)]
    dirs = rng.normal(size=(bumps, 3))
    d2 = ((points[:, None, :] - centres[None]) ** 2).sum(-1)
    return amplitude * np.exp(-d2 / (2 * radius**2)) @ dirs / np.sqrt(bumps)


def synthetic_face_model(subdivisions: int = 3, n_identity: int = 20, n_expression: int = 12,
                         seed: int = 0) -> FaceModel:
    """Ellipsoid face (≈16 × 20 × 10 cm) with n_identity global and n_expression local modes.

    Landmarks: 468 points on random triangles at their centroids (no semantic meaning; enough to
    exercise every code path)."""
    rng = np.random.default_rng(seed)
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(sphere.vertices) * np.array([8.0, 10.0, 5.0])
    f = np.asarray(sphere.faces, dtype=np.int32)
    identity = np.stack([_smooth_field(v, rng, 6, 5.0, 0.8) for _ in range(n_identity)])
    expression = np.stack([_smooth_field(v, rng, 2, 2.5, 1.0) for _ in range(n_expression)])
    lm_tri = rng.choice(len(f), 468, replace=len(f) < 468).astype(np.int32)
    uv = (v[:, :2] - v[:, :2].min(0)) / np.ptp(v[:, :2], 0)
    return FaceModel(
        neutral=v.astype(np.float32), identity_modes=identity.astype(np.float32),
        expression_modes=expression.astype(np.float32), expression_names=NAMES[:n_expression],
        triangles=f, uv=uv.astype(np.float32), triangle_uv=f.copy(),
        landmark_triangles=lm_tri, landmark_barycentric=np.full((468, 3), 1 / 3, np.float32),
        meta={"name": "synthetic", "units": "cm", "source": "synthetic", "license": "MIT"},
    )
