"""Rigid pose by Gauss-Newton on the 2-D landmark reprojection error, and a PnP start for new faces.

Frames (docs/conventions.md): model points in cm, X_cam = R·X + t, OpenCV camera, image pixels.
"""

from __future__ import annotations

import cv2
import numpy as np


def project(points_cam: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(L, 3) camera-frame cm -> (L, 2) image pixels."""
    return points_cam[:, :2] / points_cam[:, 2:3] * (K[0, 0], K[1, 1]) + (K[0, 2], K[1, 2])


def projection_jacobian(points_cam: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(L, 3) camera-frame points -> (L, 2, 3) d(pixel)/d(camera point)."""
    x, y, z = points_cam.T
    iz = 1.0 / z
    J = np.zeros((len(z), 2, 3))
    J[:, 0, 0] = K[0, 0] * iz
    J[:, 0, 2] = -K[0, 0] * x * iz * iz
    J[:, 1, 1] = K[1, 1] * iz
    J[:, 1, 2] = -K[1, 1] * y * iz * iz
    return J


def pose_jacobian(q: np.ndarray, cam: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(2L, 6) d(pixel)/d(δθ, δt) for R ← exp([δθ]×)·R, t ← t + δt; rows: all x, then all y.

    q (L, 3) = R·X (rotated model points), cam (L, 3) = q + t; d cam/d δθ_k = e_k × q."""
    L = len(q)
    fx, fy = K[0, 0], K[1, 1]
    iz = 1.0 / cam[:, 2]
    px, py = cam[:, 0] * iz * fx, cam[:, 1] * iz * fy   # pixel offsets from the principal point
    qx, qy, qz = q.T
    J = np.empty((2 * L, 6))
    Jx, Jy = J[:L], J[L:]
    Jx[:, 0] = -px * qy
    Jx[:, 1] = fx * qz + px * qx
    Jx[:, 2] = -fx * qy
    Jx[:, 3] = fx
    Jx[:, 4] = 0.0
    Jx[:, 5] = -px
    Jy[:, 0] = -fy * qz - py * qy
    Jy[:, 1] = py * qx
    Jy[:, 2] = fy * qx
    Jy[:, 3] = 0.0
    Jy[:, 4] = fy
    Jy[:, 5] = -py
    J *= np.tile(iz, 2)[:, None]
    return J


def apply_pose_update(R: np.ndarray, t: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) and δ (6,) = (δθ, δt) -> (exp([δθ]×)·R, t + δt)."""
    return cv2.Rodrigues(delta[:3])[0] @ R, t + delta[3:]


def refine_pose(points: np.ndarray, target: np.ndarray, weights: np.ndarray, K: np.ndarray,
                R: np.ndarray, t: np.ndarray, iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton on Σ c_i ‖Π(R·X_i + t) − u_i‖².

    points (L, 3) model cm; target (L, 2) px; weights (L,); R (3, 3), t (3,) start -> (R, t).
    The rotation is updated on the left (pose_jacobian)."""
    c2 = np.tile(weights, 2)
    for _ in range(iterations):
        q = points @ R.T
        cam = q + t
        r = (project(cam, K) - target).T.reshape(-1)
        J = pose_jacobian(q, cam, K)
        Jc = J * c2[:, None]
        H = Jc.T @ J
        delta = -np.linalg.solve(H + 1e-9 * np.trace(H) * np.eye(6), Jc.T @ r)
        R, t = apply_pose_update(R, t, delta)
        if np.abs(delta).max() < 1e-7:
            break
    return R, t


def initial_pose(points: np.ndarray, target: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A pose for a face seen for the first time (or re-acquired): PnP on the neutral landmarks.

    points (L, 3) model cm; target (L, 2) px -> (R (3, 3), t (3,)). Falls back to a frontal pose
    at the depth that matches the landmarks' spread when PnP fails."""
    ok, rvec, tvec = cv2.solvePnP(points.astype(np.float64), target.astype(np.float64), K, None,
                                  flags=cv2.SOLVEPNP_SQPNP)
    if ok and tvec[2, 0] > 0:
        R, _ = cv2.Rodrigues(rvec)
        return R, tvec[:, 0]
    R = np.diag([1.0, -1.0, -1.0])
    spread_model = np.ptp(points[:, 0])
    spread_image = max(np.ptp(target[:, 0]), 1.0)
    z = K[0, 0] * spread_model / spread_image
    c = target.mean(axis=0)
    t = np.array([(c[0] - K[0, 2]) * z / K[0, 0], (c[1] - K[1, 2]) * z / K[1, 1], z])
    t -= R @ points.mean(axis=0)
    return R, t
