"""Registering the 468-landmark builtin shape onto another face surface (e.g. ICT-FaceKit's neutral):
a similarity from corresponding landmarks, then a non-rigid ICP with a Laplacian stiffness that is
relaxed over the iterations, then the closest surface point (triangle + barycentric) of each landmark.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from magicmirror.facemodel.deform import cotangent_laplacian
from magicmirror.facemodel.surface import Surface


def similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares s, R, t with dst ≈ s R src + t (Umeyama 1991). src, dst: (k, 3)."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    u, d, vt = np.linalg.svd(b.T @ a / len(src))
    e = np.eye(3)
    e[2, 2] = np.sign(np.linalg.det(u @ vt))
    rot = u @ e @ vt
    scale = float(np.trace(np.diag(d) @ e) / a.var(axis=0).sum())
    return scale, rot, mu_d - scale * rot @ mu_s


def nonrigid_icp(source: np.ndarray, triangles: np.ndarray, target: Surface,
                 landmark_idx: np.ndarray, landmark_pos: np.ndarray,
                 stiffness: tuple[float, ...] = (50.0, 20.0, 8.0, 3.0, 1.0),
                 landmark_weight: float | np.ndarray = 1.0, iterations_per_level: int = 3) -> np.ndarray:
    """Deform source (n, 3) onto the target surface: minimise
    stiffness·|L (X - S)|² + |X - closest(X)|² + Σ landmark_weight·|X[idx] - landmark_pos|²
    (landmark_weight a scalar or one per landmark),
    L the source's cotangent Laplacian (so the deformation, not the shape, is kept smooth).
    Returns (n, 3) float64."""
    s = np.asarray(source, dtype=np.float64)
    n = len(s)
    lap, mass = cotangent_laplacian(s, triangles)
    lap = sp.diags(1.0 / np.sqrt(mass)) @ lap
    q = (lap.T @ lap).tocsr()
    w = np.broadcast_to(np.sqrt(np.asarray(landmark_weight, dtype=np.float64)), (len(landmark_idx),))
    sel = sp.csr_matrix((w, (np.arange(len(landmark_idx)), landmark_idx)), shape=(len(landmark_idx), n))
    x = s.copy()
    for alpha in stiffness:
        for _ in range(iterations_per_level):
            closest, _, _ = target.closest(x)
            a = (alpha * q + sp.eye(n) + sel.T @ sel).tocsc()
            rhs = alpha * (q @ s) + closest + sel.T @ (w[:, None] * landmark_pos)
            solve = spla.factorized(a)
            x = np.column_stack([solve(rhs[:, d]) for d in range(3)])
    return x
