"""Second-order spherical-harmonics lighting and per-vertex grey albedo (paper Eq. 1).

I(n_i, ρ_i | γ) = ρ_i Σ_j γ_j φ_j(n_i): each view has its own 9 coefficients γ (photos differ in
exposure and light), the albedo ρ is shared. Solved by alternating linear least squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Real SH normalization constants, bands 0..2.
_C0, _C1 = 0.282095, 0.488603
_C2, _C3, _C4 = 1.092548, 0.315392, 0.546274


def sh_basis(normals: np.ndarray) -> np.ndarray:
    """(..., 3) unit normals -> (..., 9) second-order real SH basis φ(n)."""
    x, y, z = normals[..., 0], normals[..., 1], normals[..., 2]
    return np.stack([np.full_like(x, _C0), _C1 * y, _C1 * z, _C1 * x, _C2 * x * y, _C2 * y * z,
                     _C3 * (3 * z * z - 1), _C2 * x * z, _C4 * (x * x - y * y)], axis=-1)


@dataclass(frozen=True)
class Lighting:
    """albedo (n,) float32 grey in [0, 1]; sh (views, 9) float64 coefficients γ per view (camera frame
    normals); residual: RMS of I − ρ·γᵀφ over observed samples (grey in [0, 1])."""

    albedo: np.ndarray
    sh: np.ndarray
    residual: float


def fit_lighting(intensity: np.ndarray, observed: np.ndarray, normals_cam: np.ndarray,
                 iterations: int = 6) -> Lighting:
    """intensity (v, n) grey in [0, 1] sampled at each vertex's projection; observed (v, n) bool;
    normals_cam (v, n, 3) unit vertex normals in each view's camera frame -> Lighting."""
    phi = sh_basis(normals_cam)  # (v, n, 9)
    nv, n = intensity.shape
    rho = np.ones(n)
    gamma = np.zeros((nv, 9))
    obs = observed.astype(np.float64)
    for _ in range(iterations):
        for j in range(nv):
            m = observed[j]
            if m.sum() >= 9:
                gamma[j] = np.linalg.lstsq(phi[j, m] * rho[m, None], intensity[j, m], rcond=None)[0]
        shade = np.einsum("vnk,vk->vn", phi, gamma)
        den = (obs * shade * shade).sum(axis=0)
        seen = den > 1e-9
        rho[seen] = (obs * shade * intensity).sum(axis=0)[seen] / den[seen]
        rho[~seen] = np.median(rho[seen]) if seen.any() else 1.0
    top = max(float(np.percentile(rho, 99)), 1e-6)  # fix the ρ·γ scale ambiguity: albedo within [0, 1]
    rho, gamma = rho / top, gamma * top
    pred = rho[None] * np.einsum("vnk,vk->vn", phi, gamma)
    res = float(np.sqrt(((pred - intensity) ** 2)[observed].mean())) if observed.any() else 0.0
    return Lighting(np.clip(rho, 0, 1).astype(np.float32), gamma, res)
