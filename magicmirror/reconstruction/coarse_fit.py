"""Coarse fit (paper 4.1, first stage): shared identity, per-view pose and one focal length, to landmarks.

Minimizes Σ_views Σ_landmarks w_l ‖Π_j(R_j L_l(α) + t_j) − u_lj‖² / (σ s_j)² + ‖α‖², where L(α) are the face
model's landmark points for identity coefficients α ~ N(0, 1), s_j the face's inter-ocular distance in
view j's pixels (fixed after initialization, so every view weighs the same), σ the landmark noise as a
fraction of it. The focal length is shared as a multiple of each image's longer side (one camera), the
principal point is the image centre. Cameras are OpenCV pinholes (docs/conventions.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from magicmirror.facemodel.pack import FaceModel
from magicmirror.frames import FRONTAL
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.reconstruction.landmark_sets import EYE_OUTER, FACE_OVAL, landmark_weights


@dataclass(frozen=True)
class CoarseFit:
    """identity (k,) coefficients; cameras per view; focal_factor = f / longer image side;
    vertices (n, 3) float64 cm: the fitted neutral; landmarks3d (468, 3) cm; iod_px (views,) the
    fitted inter-ocular distance in each view's pixels; view_error (views,) mean landmark error / iod."""

    identity: np.ndarray
    cameras: list[ViewCamera]
    focal_factor: float
    vertices: np.ndarray
    landmarks3d: np.ndarray
    iod_px: np.ndarray
    view_error: np.ndarray


def landmark_basis(model: FaceModel, n_identity: int) -> tuple[np.ndarray, np.ndarray]:
    """-> mean landmarks (468, 3) and identity landmark modes (k, 468, 3), float64 cm."""
    k = min(n_identity, model.identity_modes.shape[0])
    L0 = model.landmark_vertices(model.neutral.astype(np.float64))
    LB = model.landmark_vertices(model.identity_modes[:k].astype(np.float64))
    return L0, LB


def intrinsics(focal_factor: float, width: int, height: int) -> np.ndarray:
    f = focal_factor * max(width, height)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


def _init_pose(L0: np.ndarray, lm2d: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    inner = np.setdiff1d(np.arange(468), FACE_OVAL)
    rvec0 = Rotation.from_matrix(FRONTAL).as_rotvec()
    depth = K[0, 0] * np.ptp(L0[inner, 0]) / max(np.ptp(lm2d[inner, 0]), 1.0)
    t0 = np.array([0.0, 0.0, depth])
    ok, rvec, tvec = cv2.solvePnP(L0[inner], lm2d[inner].astype(np.float64), K, None,
                                  rvec0.reshape(3, 1), t0.reshape(3, 1), True, cv2.SOLVEPNP_ITERATIVE)
    if not ok or tvec[2, 0] <= 0:
        return rvec0, t0
    return rvec.ravel(), tvec.ravel()


def _skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) cross-product matrices [v]×."""
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1), np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


class _Problem:
    """Residuals and analytic Jacobian of the coarse-fit energy; rotations updated on the manifold."""

    def __init__(self, L0, LB, lm, w, longer, centres, focal_prior, focal_sigma):
        self.L0, self.LB, self.lm, self.w = L0, LB, lm, w
        self.longer, self.centres = longer, centres
        self.log_f0, self.focal_sigma = np.log(focal_prior), focal_sigma

    def residuals(self, a, R, t, log_f, jacobian=False):
        nv, k = len(R), len(a)
        P = self.L0 + np.tensordot(a, self.LB, axes=1)  # (468, 3)
        c = np.einsum("vij,mj->vmi", R, P) + t[:, None, :]  # (v, 468, 3)
        f = np.exp(log_f) * self.longer  # (v,)
        z = c[..., 2:3]
        uv = c[..., :2] / z * f[:, None, None] + self.centres[:, None, :]
        r = np.concatenate([((uv - self.lm) * self.w).ravel(), a, [(log_f - self.log_f0) / self.focal_sigma]])
        if not jacobian:
            return r
        # du/dc (v, 468, 2, 3), scaled by the residual weights
        dudc = np.zeros(c.shape[:2] + (2, 3))
        dudc[..., 0, 0] = dudc[..., 1, 1] = (f[:, None] / z[..., 0])
        dudc[..., :, 2] = -(uv - self.centres[:, None, :]) / z
        dudc *= self.w[..., None]
        n_obs = nv * 468 * 2
        J = np.zeros((len(r), k + 6 * nv + 1))
        dcda = np.einsum("vij,kmj->vmik", R, self.LB)  # (v, 468, 3, k)
        J[:n_obs, :k] = np.einsum("vmpi,vmik->vmpk", dudc, dcda).reshape(n_obs, k)
        drot = np.einsum("vmpi,vmij->vmpj", dudc, -_skew(c - t[:, None, :]))  # (v, 468, 2, 3)
        rows = np.arange(n_obs).reshape(nv, 468 * 2)
        for j in range(nv):
            J[rows[j], k + 6 * j:k + 6 * j + 3] = drot[j].reshape(-1, 3)
            J[rows[j], k + 6 * j + 3:k + 6 * j + 6] = dudc[j].reshape(-1, 3)
        J[:n_obs, -1] = ((uv - self.centres[:, None, :]) * self.w).ravel()
        J[n_obs:n_obs + k, :k] = np.eye(k)
        J[-1, -1] = 1.0 / self.focal_sigma
        return r, J


def _levenberg_marquardt(prob: _Problem, a, R, t, log_f, iterations: int = 30):
    """Damped Gauss-Newton on (α, per-view rotation increments and t, log f)."""
    k, nv = len(a), len(R)
    r, J = prob.residuals(a, R, t, log_f, jacobian=True)
    cost, lam = r @ r, 1e-3
    for _ in range(iterations):
        H, g = J.T @ J, J.T @ r
        step = -np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-9), g)
        dR = Rotation.from_rotvec(step[k:k + 6 * nv].reshape(nv, 6)[:, :3]).as_matrix()
        cand = (a + step[:k], dR @ R, t + step[k:k + 6 * nv].reshape(nv, 6)[:, 3:], log_f + step[-1])
        r_new = prob.residuals(*cand)
        if r_new @ r_new < cost:
            done = cost - r_new @ r_new < 1e-7 * cost
            a, R, t, log_f = cand
            r, J = prob.residuals(a, R, t, log_f, jacobian=True)
            cost, lam = r @ r, max(lam / 3, 1e-7)
            if done:
                break
        else:
            lam *= 4
            if lam > 1e6:
                break
    return a, R, t, log_f


def fit_coarse(model: FaceModel, landmarks: list[np.ndarray], sizes: list[tuple[int, int]],
               n_identity: int = 40, sigma: float = 0.02, focal_prior: float = 1.2,
               focal_sigma: float = 0.5) -> CoarseFit:
    """Fit identity, poses and focal length to each view's (468, 2+) landmarks (image px).

    sizes: (width, height) per view. focal_prior: expected f / longer side (log-normal, focal_sigma).
    """
    L0, LB = landmark_basis(model, n_identity)
    k, nv = len(LB), len(landmarks)
    lm = np.stack([np.asarray(m, np.float64)[:, :2] for m in landmarks])  # (v, 468, 2)
    longer = np.array([max(w, h) for w, h in sizes], np.float64)
    centres = np.array([[w / 2.0, h / 2.0] for w, h in sizes])
    poses = [_init_pose(L0, lm[j], intrinsics(focal_prior, *sizes[j])) for j in range(nv)]
    R0 = Rotation.from_rotvec(np.stack([p[0] for p in poses])).as_matrix()
    t0 = np.stack([p[1] for p in poses])
    iod3d = np.linalg.norm(L0[EYE_OUTER[0]] - L0[EYE_OUTER[1]])
    scale = focal_prior * longer * iod3d / t0[:, 2]  # inter-ocular distance in px per view
    w = np.sqrt(landmark_weights())[None, :, None] / (sigma * scale[:, None, None])
    prob = _Problem(L0, LB, lm, np.broadcast_to(w, lm.shape), longer, centres, focal_prior, focal_sigma)
    a, R, t, log_f = _levenberg_marquardt(prob, np.zeros(k), R0, t0, np.log(focal_prior))
    ff = float(np.exp(log_f))
    vertices = model.neutral.astype(np.float64) + np.tensordot(a, model.identity_modes[:k].astype(np.float64), axes=1)
    L = L0 + np.tensordot(a, LB, axes=1)
    cameras = [ViewCamera(intrinsics(ff, *sizes[j]), R[j], t[j], int(sizes[j][0]), int(sizes[j][1]))
               for j in range(nv)]
    return CoarseFit(a, cameras, ff, vertices, L, view_iod_px(L, cameras),
                     reprojection_error_iod(L, cameras, landmarks))


def view_iod_px(landmarks3d: np.ndarray, cameras: list[ViewCamera]) -> np.ndarray:
    """Inter-ocular distance (outer corners) in each view's pixels at the face's depth, free of
    foreshortening: 3D distance × f / depth of the eyes' midpoint. -> (views,)"""
    a, b = landmarks3d[EYE_OUTER[0]], landmarks3d[EYE_OUTER[1]]
    d3 = np.linalg.norm(a - b)
    return np.array([cam.K[0, 0] * d3 / cam.to_camera((a + b) / 2)[2] for cam in cameras])


def reprojection_error_iod(landmarks3d: np.ndarray, cameras: list[ViewCamera],
                           landmarks: list[np.ndarray]) -> np.ndarray:
    """(468, 3) model landmarks, cameras, detected (468, 2+) px per view -> (views,) mean error / IOD."""
    iod = view_iod_px(landmarks3d, cameras)
    return np.array([np.linalg.norm(cam.project(landmarks3d)[0] - np.asarray(m)[:, :2], axis=1).mean() / s
                     for cam, m, s in zip(cameras, landmarks, iod, strict=True)])
