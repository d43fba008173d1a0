"""Photo-consistent 2D displacements of projected vertices across views (paper Eq. 2), Gauss-Newton.

For vertex i seen in views j, minimize Σ_j ‖I_j(u_i^j + Δu_i^j) − I(u_i)‖² + λ_reg‖Δu_i^j‖², where I(u_i)
is the vertex's appearance in its best view (normal closest to the view ray; Δu there is 0). As in
multi-view stereo practice, the appearance is a small patch rather than one pixel (a single grey value
does not fix a 2D shift): a P×P grid on the vertex's tangent plane, projected into every view, so the
patch follows each view's foreshortening; patches are compared after removing their mean and
contrast (views differ in exposure). All (vertex, view) pairs are solved at once, vectorized.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from magicmirror.reconstruction.camera import ViewCamera


@dataclass(frozen=True)
class Displacements:
    """One row per (vertex, non-best view) pair that passed the checks, plus the best-view rows.

    vertex (m,) int vertex index; view (m,) int; uv (m, 2) float64 displaced projection u + Δu, full
    image pixels; shift (m,) float64 |Δu| px; ncc (m,) float64 final patch correlation (1 in the best view)."""

    vertex: np.ndarray
    view: np.ndarray
    uv: np.ndarray
    shift: np.ndarray
    ncc: np.ndarray


@dataclass(frozen=True)
class GreyView:
    """A view prepared for sampling: grey (h, w) float32 in [0, 1] at `scale` × the photo's size,
    blurred; gx, gy its derivatives per working pixel."""

    grey: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    scale: float


def prepare_view(rgb: np.ndarray, scale: float, blur: float) -> GreyView:
    """(h, w, 3) uint8 RGB -> GreyView resized by scale (≤ 1), Gaussian-blurred by `blur` working px."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    if scale < 1.0:
        grey = cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    grey = cv2.GaussianBlur(grey, (0, 0), blur)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    return GreyView(grey, gx, gy, scale)


def sample_bilinear(img: np.ndarray, pts: np.ndarray, border: int = cv2.BORDER_REFLECT) -> np.ndarray:
    """(h, w) float32, (..., 2) px (pixel centres at +0.5) -> (...) bilinear samples."""
    flat = pts.reshape(-1, 2).astype(np.float32) - 0.5
    n = len(flat)
    if n == 0:
        return np.zeros(pts.shape[:-1], np.float32)
    width = 1024  # cv2.remap wants maps under 32767 rows: lay the points out as rows of 1024
    padded = np.zeros((-(-n // width) * width, 2), np.float32)
    padded[:n] = flat
    grid = padded.reshape(-1, width, 2)
    out = cv2.remap(img, grid[..., 0], grid[..., 1], cv2.INTER_LINEAR, borderMode=border)
    return out.reshape(-1)[:n].reshape(pts.shape[:-1])





def _normalize(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, k) patches -> zero-mean unit-norm patches and their standard deviations."""
    c = p - p.mean(axis=1, keepdims=True)
    sd = np.sqrt((c * c).mean(axis=1)) + 1e-6
    return c / sd[:, None], sd


def tangent_grid(vertices: np.ndarray, normals: np.ndarray, spacing: np.ndarray, size: int) -> np.ndarray:
    """(m, 3), (m, 3) unit, (m,) cm -> (m, size², 3) grid points on each vertex's tangent plane."""
    helper = np.where(np.abs(normals[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t1 = np.cross(normals, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(normals, t1)
    o = np.arange(size) - (size - 1) / 2
    a, b = np.meshgrid(o, o, indexing="ij")
    offs = a.ravel()[None, :, None] * t1[:, None] + b.ravel()[None, :, None] * t2[:, None]
    return vertices[:, None] + spacing[:, None, None] * offs


def solve_displacements(views: list[GreyView], cameras: list[ViewCamera], vertices: np.ndarray,
                        normals: np.ndarray, visible: np.ndarray, lambda_reg: float, patch: int = 7,
                        iterations: int = 8, min_ncc: float = 0.6, max_shift: float = 0.08,
                        iod_px: np.ndarray | None = None, coarse_views: list[GreyView] | None = None,
                        min_cos: float = 0.5) -> Displacements:
    """Eq. 2 for the vertices given (m, 3) with unit normals (m, 3) and visibility (views, m).

    lambda_reg weighs ‖Δu‖² (working px²) against the mean squared normalized-patch residual.
    Pairs whose final correlation is below min_ncc or whose shift exceeds max_shift × IOD are dropped.
    coarse_views: the same views blurred more (same scale); when given, Gauss-Newton runs on them
    first and continues on `views` from there (a wider basin for larger coarse-fit errors).
    min_cos: a non-best view takes part only where the cosine between normal and view ray exceeds
    this (grazing views squeeze the patch below the blur scale; measured on synthetic renders with
    exact geometry, their matches drift several pixels).
    """
    nv, m = visible.shape
    cos = np.stack([np.einsum("md,md->m", normals, cam.view_direction(vertices)) for cam in cameras])
    best = np.argmax(np.where(visible, cos, -np.inf), axis=0)  # (m,)
    has = visible.any(axis=0)
    depth = np.stack([cam.to_camera(vertices)[:, 2] for cam in cameras])  # (views, m)
    focal = np.array([cam.K[0, 0] * view.scale for cam, view in zip(cameras, views, strict=True)])
    spacing = depth[best, np.arange(m)] / focal[best]  # one working pixel in the best view, cm
    grid = tangent_grid(vertices, normals, spacing, patch)  # (m, P², 3)
    levels = [views] if coarse_views is None else [coarse_views, views]
    refs = []
    for level in levels:
        ref = np.zeros((m, patch * patch))
        for j in range(nv):
            sel = has & (best == j)
            ref[sel] = sample_bilinear(level[j].grey, cameras[j].project(grid[sel])[0] * level[j].scale)
        refs.append(_normalize(ref))
    ref_sd = refs[-1][1]
    iod = np.ones(nv) if iod_px is None else iod_px
    centres = np.stack([cam.project(vertices)[0] for cam in cameras])  # (views, m, 2)
    idx_best = np.flatnonzero(has)
    out = [[idx_best, best[has], centres[best[has], idx_best], np.zeros(has.sum()), np.ones(has.sum())]]
    for j in range(nv):
        idx = np.flatnonzero(visible[j] & (best != j) & (ref_sd > 0.01) & (cos[j] > min_cos))
        if len(idx) == 0:
            continue
        s = views[j].scale
        pts = cameras[j].project(grid[idx])[0] * s  # (k, P², 2) working px
        du = np.zeros((len(idx), 2))
        for level, (ref_n, _) in zip(levels, refs, strict=True):
            du, ncc = align_patches(level[j], pts, ref_n[idx], lambda_reg, iterations, du)
        shift = np.linalg.norm(du, axis=1) / s
        ok = (ncc > min_ncc) & (shift < max_shift * iod[j])
        out.append([idx[ok], np.full(ok.sum(), j), centres[j, idx[ok]] + du[ok] / s, shift[ok], ncc[ok]])
    cols = [np.concatenate([o[c] for o in out]) for c in range(5)]
    return Displacements(cols[0].astype(np.int64), cols[1].astype(np.int64), cols[2], cols[3], cols[4])


def align_patches(view: GreyView, pts: np.ndarray, ref_n: np.ndarray, lambda_reg: float,
                  iterations: int, du0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Shifts (k, 2) working px minimizing mean‖N(I(pts + Δu)) − ref‖² + λ‖Δu‖², from du0 (default 0);
    returns them and the final ZNCC. pts (k, P², 2) working px; ref_n (k, P²) normalized patches."""
    du = np.zeros((len(ref_n), 2)) if du0 is None else np.array(du0, np.float64)
    for _ in range(iterations):
        p = pts + du[:, None, :]
        val_n, sd = _normalize(sample_bilinear(view.grey, p))
        gx = sample_bilinear(view.gx, p)
        gy = sample_bilinear(view.gy, p)
        jx = (gx - gx.mean(axis=1, keepdims=True)) / sd[:, None]
        jy = (gy - gy.mean(axis=1, keepdims=True)) / sd[:, None]
        r = val_n - ref_n
        a = (jx * jx).mean(axis=1) + lambda_reg
        b = (jx * jy).mean(axis=1)
        c = (jy * jy).mean(axis=1) + lambda_reg
        g0 = (jx * r).mean(axis=1) + lambda_reg * du[:, 0]
        g1 = (jy * r).mean(axis=1) + lambda_reg * du[:, 1]
        det = a * c - b * b
        step = np.stack([(c * g0 - b * g1) / det, (a * g1 - b * g0) / det], axis=1)
        du -= np.clip(step, -2.0, 2.0)
    val_n, _ = _normalize(sample_bilinear(view.grey, pts + du[:, None, :]))
    return du, (val_n * ref_n).mean(axis=1)


def photo_consistency(views: list[GreyView], cameras: list[ViewCamera], vertices: np.ndarray,
                      normals: np.ndarray, visible: np.ndarray, patch: int = 7) -> float:
    """Mean patch correlation (ZNCC) between each vertex's best view and its other views, with no
    displacement: how well the mesh and cameras explain the photos (1 = perfectly)."""
    d = solve_displacements(views, cameras, vertices, normals, visible, 0.0, patch=patch, iterations=0,
                            min_ncc=-np.inf, max_shift=np.inf)
    others = d.ncc[np.count_nonzero(visible.any(axis=0)):]  # the best-view rows come first
    return float(others.mean()) if len(others) else float("nan")
