"""Bundle adjustment (paper Eq. 3): points, shared focal length and per-view poses, sparse least squares.

E = Σ_obs ‖Π(R_j v_i + t_j) − (u_i^j + Δu_i^j)‖² over the photo-consistent correspondences (and the
detected landmarks, observations of the face model's landmark points), each residual divided by
σ_obs × the view's inter-ocular distance in pixels, plus a weak prior ‖v_i − v_i⁰‖/σ_point that fixes the
similarity gauge and keeps points seen once where the coarse fit put them. Solved with
scipy.optimize.least_squares (trf, robust soft-L1 loss) on a sparse Jacobian pattern: each observation
touches its point, its view's pose and the focal length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.reconstruction.coarse_fit import intrinsics


@dataclass(frozen=True)
class Observations:
    """point (k,) int index into the points; view (k,) int; uv (k, 2) px; weight (k,) ≥ 0."""

    point: np.ndarray
    view: np.ndarray
    uv: np.ndarray
    weight: np.ndarray


@dataclass(frozen=True)
class BundleResult:
    """points (m, 3) cm model frame; cameras per view; focal_factor f / longer side; squared (non-robust)
    normalized residuals summed, before and after."""

    points: np.ndarray
    cameras: list[ViewCamera]
    focal_factor: float
    cost_before: float
    cost_after: float


def _pattern(obs: Observations, n_points: int, n_views: int) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Jacobian (rows, cols, shape): per observation its u and v rows, each over 3 point columns,
    6 pose columns (rotation increment, translation) and the focal column; then the priors."""
    k = len(obs.point)
    n_par = 3 * n_points + 6 * n_views + 1
    rows = np.repeat(np.arange(2 * k), 10)
    pc = 3 * obs.point[:, None] + np.arange(3)
    vc = 3 * n_points + 6 * obs.view[:, None] + np.arange(6)
    cols = np.concatenate([pc, vc, np.full((k, 1), n_par - 1)], axis=1)  # (k, 10)
    cols = np.repeat(cols, 2, axis=0).ravel()
    prior_rows = 2 * k + np.arange(3 * n_points)
    rows = np.concatenate([rows, prior_rows, [2 * k + 3 * n_points]])
    cols = np.concatenate([cols, np.arange(3 * n_points), [n_par - 1]])
    return rows, cols, (2 * k + 3 * n_points + 1, n_par)


def bundle_adjust(points: np.ndarray, cameras: list[ViewCamera], focal_factor: float, obs: Observations,
                  iod_px: np.ndarray, sigma_obs: float = 0.01, sigma_point: float = 0.5,
                  focal_sigma: float = 0.2, max_nfev: int = 25) -> BundleResult:
    """Refine (m, 3) points, each camera's pose and the shared focal factor against the observations."""
    m, nv = len(points), len(cameras)
    R0 = np.stack([c.R for c in cameras])
    t0 = np.stack([c.t for c in cameras])
    sizes = [(c.width, c.height) for c in cameras]
    longer = np.array([max(s) for s in sizes], np.float64)
    centres = np.array([[w / 2.0, h / 2.0] for w, h in sizes])
    wscale = (np.sqrt(obs.weight) / (sigma_obs * iod_px[obs.view]))[:, None]
    p0 = points.astype(np.float64).ravel()
    log_f0 = np.log(focal_factor)

    def unpack(x):
        P = x[:3 * m].reshape(m, 3)
        cam = x[3 * m:3 * m + 6 * nv].reshape(nv, 6)
        R = Rotation.from_rotvec(cam[:, :3]).as_matrix() @ R0
        return P, R, t0 + cam[:, 3:], np.exp(x[-1])

    def residuals(x):
        P, R, t, ff = unpack(x)
        c = np.einsum("kij,kj->ki", R[obs.view], P[obs.point]) + t[obs.view]
        uv = c[:, :2] / c[:, 2:3] * (ff * longer[obs.view])[:, None] + centres[obs.view]
        return np.concatenate([((uv - obs.uv) * wscale).ravel(), (x[:3 * m] - p0) / sigma_point,
                               [(x[-1] - log_f0) / focal_sigma]])

    rows, cols, shape = _pattern(obs, m, nv)
    k = len(obs.point)

    def jacobian(x):
        # Analytic entries in the sparse pattern's order: per observation row, 3 point, 3 rotation
        # (left increment, exact at the current rotation up to O(|ω|)), 3 translation, 1 focal column.
        P, R, t, ff = unpack(x)
        Rv = R[obs.view]
        c = np.einsum("kij,kj->ki", Rv, P[obs.point]) + t[obs.view]
        f = ff * longer[obs.view]
        z = c[:, 2]
        duv = c[:, :2] / z[:, None] * f[:, None]
        dudc = np.zeros((k, 2, 3))
        dudc[:, 0, 0] = dudc[:, 1, 1] = f / z
        dudc[:, :, 2] = -duv / z[:, None]
        dudc *= wscale[:, :, None]
        rc = c - t[obs.view]
        skew = np.zeros((k, 3, 3))
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -rc[:, 2], rc[:, 1], -rc[:, 0]
        skew -= skew.transpose(0, 2, 1)
        blocks = np.concatenate([dudc @ Rv, -dudc @ skew, dudc, (duv * wscale)[:, :, None]], axis=2)
        data = np.concatenate([blocks.reshape(-1), np.full(3 * m, 1.0 / sigma_point), [1.0 / focal_sigma]])
        return sp.csr_matrix((data, (rows, cols)), shape=shape)

    x0 = np.concatenate([p0, np.zeros(6 * nv), [log_f0]])
    sol = least_squares(residuals, x0, jac=jacobian, method="trf", loss="soft_l1",
                        f_scale=3.0, tr_solver="lsmr", x_scale="jac", max_nfev=max_nfev)
    P, R, t, ff = unpack(sol.x)
    cams = [ViewCamera(intrinsics(ff, *sizes[j]), R[j], t[j], *sizes[j]) for j in range(nv)]
    r0, r1 = residuals(x0), residuals(sol.x)
    return BundleResult(P, cams, float(ff), float(r0 @ r0), float(r1 @ r1))
