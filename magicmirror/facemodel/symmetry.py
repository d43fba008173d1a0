"""Left/right structure of a face mesh: the mirror pairing of its vertices, the symmetry frame, and
symmetrization. Model frame: the mirror is x -> -x (docs/conventions.md)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

MIRROR = np.diag([-1.0, 1.0, 1.0])


def mirror_pairing(points: np.ndarray) -> np.ndarray:
    """(n,) int32 involution sigma: vertex sigma[i] is the mirror partner of vertex i (i on the midline).

    points: (n, 3) roughly symmetric about the plane x = 0.
    The cost |p_i - M p_j| is symmetric in (i, j), so the optimal assignment is (almost always) an
    involution; a vertex whose partner does not point back is made its own partner.
    """
    p = np.asarray(points, dtype=np.float64)
    cost = np.linalg.norm(p[:, None, :] - (p @ MIRROR)[None, :, :], axis=2)
    _, sigma = linear_sum_assignment(cost)
    broken = sigma[sigma] != np.arange(len(p))
    sigma[broken] = np.nonzero(broken)[0]
    return sigma.astype(np.int32)


def symmetry_frame(points: np.ndarray, sigma: np.ndarray, up: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and centre c putting the mirror plane at x = 0: aligned = (points - c) @ R.T.

    The plane normal is the dominant direction of the pair differences p_i - p_sigma(i); the plane
    holds the pair midpoints. `up` = (low, high) vertex indices fixes the pitch: the projection of
    p_high - p_low on the plane becomes +Y. The sign of X keeps the input's handedness.
    """
    p = np.asarray(points, dtype=np.float64)
    d = p - p[sigma]
    paired = sigma != np.arange(len(p))
    _, _, vt = np.linalg.svd(d[paired], full_matrices=False)
    x = vt[0] * np.sign(vt[0][0] or 1.0)
    centre = ((p + p[sigma]) / 2).mean(axis=0)
    yv = p[up[1]] - p[up[0]]
    y = yv - x * (x @ yv)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    return np.stack([x, y, z]), centre


def symmetrize(points: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """(n, 3) exactly mirror-symmetric shape: the mean of each point and its partner's mirror image."""
    p = np.asarray(points, dtype=np.float64)
    sym = (p + p[sigma] @ MIRROR) / 2
    sym[sigma == np.arange(len(p)), 0] = 0.0
    return sym


def mirror_field(field: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """(n, 3) displacement field mirrored to the other side: out[i] = M field[sigma[i]]."""
    return np.asarray(field)[sigma] @ MIRROR


def mirror_error(points: np.ndarray, sigma: np.ndarray) -> float:
    """Mean |p_i - M p_sigma(i)|: 0 for an exactly symmetric shape (same units as points)."""
    p = np.asarray(points, dtype=np.float64)
    return float(np.linalg.norm(p - p[sigma] @ MIRROR, axis=1).mean())
