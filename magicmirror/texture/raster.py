"""Vectorized triangle rasterization in numpy: which triangle covers each pixel, with barycentrics.

One routine serves the three uses of the texture stage: triangles drawn in UV space (texel ->
surface point), the z-buffer of a view (pixel -> nearest surface) and the preview renderer.
Pixel centres are at integer + 0.5 (docs/conventions.md), so pixel (x, y) is covered when the
point (x + 0.5, y + 0.5) lies inside the triangle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_CHUNK = 4_000_000  # candidate pixels per batch: bounds the memory of large triangles


@dataclass(frozen=True)
class Raster:
    """triangle (h, w) int32, -1 where empty; barycentric (h, w, 3) float32 (zero where empty);
    depth (h, w) float32, +inf where empty (zeros when no depth was given)."""

    triangle: np.ndarray
    barycentric: np.ndarray
    depth: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        return self.triangle >= 0


def _candidates(corners: np.ndarray, width: int, height: int):
    """Per triangle the pixel bounding box; yields (triangle ids, x, y) of candidate pixels in chunks."""
    lo = np.floor(corners.min(axis=1) - 0.5).astype(np.int64) + 1
    hi = np.floor(corners.max(axis=1) - 0.5).astype(np.int64)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [width - 1, height - 1])
    size = np.clip(hi - lo + 1, 0, None)
    count = size[:, 0] * size[:, 1]
    ids = np.flatnonzero(count > 0)
    if ids.size == 0:
        return
    cum = np.cumsum(count[ids])
    start = 0
    while start < ids.size:
        base = cum[start - 1] if start else 0
        stop = int(np.searchsorted(cum, base + _CHUNK, side="right"))
        stop = max(stop, start + 1)
        chunk = ids[start:stop]
        n = count[chunk]
        tri = np.repeat(chunk, n)
        offset = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
        w = size[tri, 0]
        yield tri, lo[tri, 0] + offset % w, lo[tri, 1] + offset // w
        start = stop


def _affine(corners: np.ndarray) -> np.ndarray:
    """(f, 2, 3) float32 per triangle: beta and gamma as a x + b y + c of the pixel centre."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1 = b - a, c - a
    det = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    inv = np.where(np.abs(det) > 1e-12, 1.0 / np.where(det == 0, 1.0, det), 0.0)
    # beta = ((x - ax) v1y - v1x (y - ay)) / det; gamma = (v0x (y - ay) - (x - ax) v0y) / det
    beta = np.stack([v1[:, 1], -v1[:, 0], -a[:, 0] * v1[:, 1] + v1[:, 0] * a[:, 1]], axis=1) * inv[:, None]
    gamma = np.stack([-v0[:, 1], v0[:, 0], a[:, 0] * v0[:, 1] - v0[:, 0] * a[:, 1]], axis=1) * inv[:, None]
    # degenerate triangles get beta = gamma = 0 and alpha = 1: push them outside instead
    beta[inv == 0, 2] = -1.0
    return np.stack([beta, gamma], axis=1).astype(np.float32)


def _barycentric(coef: np.ndarray, tri: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """(k, 3) float32 barycentric coordinates of pixel centres (px + 0.5, py + 0.5) in their triangles."""
    qx = px.astype(np.float32) + np.float32(0.5)
    qy = py.astype(np.float32) + np.float32(0.5)
    c = coef[tri]
    beta = c[:, 0, 0] * qx + c[:, 0, 1] * qy + c[:, 0, 2]
    gamma = c[:, 1, 0] * qx + c[:, 1, 1] * qy + c[:, 1, 2]
    return np.stack([1.0 - beta - gamma, beta, gamma], axis=1)


def rasterize(points: np.ndarray, triangles: np.ndarray, width: int, height: int,
              depth: np.ndarray | None = None, eps: float = 1e-5) -> Raster:
    """Draw triangles into a (height, width) grid.

    points:    (n, 2) float, pixel coordinates (x right, y down; pixel centres at +0.5).
    triangles: (f, 3) int indices into points; either winding.
    depth:     (n,) float per point, smaller = nearer; the nearest triangle wins each pixel.
               Without it, the last triangle drawn wins (use for non-overlapping UV layouts).
    eps:       barycentric tolerance; a small positive value closes cracks on shared edges.
    """
    points = np.asarray(points, np.float64)
    triangles = np.asarray(triangles, np.int64)
    tri_img = np.full(height * width, -1, np.int32)
    bary_img = np.zeros((height * width, 3), np.float32)
    z_img = np.full(height * width, np.inf, np.float32)
    if triangles.size == 0:
        return _as_raster(tri_img, bary_img, z_img, width, height, depth is not None)
    corners = points[triangles]
    coef = _affine(corners)
    zc = None if depth is None else np.asarray(depth, np.float64)[triangles]
    for tri, px, py in _candidates(corners, width, height):
        bary = _barycentric(coef, tri, px, py)
        inside = (bary >= -eps).all(axis=1)
        tri, bary = tri[inside], bary[inside]
        pix = py[inside] * width + px[inside]
        if zc is None:
            tri_img[pix] = tri
            bary_img[pix] = bary
            continue
        z = np.einsum("kc,kc->k", zc[tri], bary).astype(np.float32)
        np.minimum.at(z_img, pix, z)
        win = z <= z_img[pix]
        tri_img[pix[win]] = tri[win]
        bary_img[pix[win]] = bary[win]
    return _as_raster(tri_img, bary_img, z_img, width, height, depth is not None)


def _as_raster(tri, bary, z, width, height, with_depth) -> Raster:
    if not with_depth:
        z = np.where(tri >= 0, 0.0, np.inf).astype(np.float32)
    return Raster(tri.reshape(height, width), bary.reshape(height, width, 3), z.reshape(height, width))


def coverage_count(points: np.ndarray, triangles: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width) int32: how many triangles strictly cover each pixel centre (UV overlap test)."""
    points = np.asarray(points, np.float64)
    corners = points[np.asarray(triangles, np.int64)]
    coef = _affine(corners)
    count = np.zeros(height * width, np.int64)
    for tri, px, py in _candidates(corners, width, height):
        inside = (_barycentric(coef, tri, px, py) > 1e-4).all(axis=1)
        count += np.bincount(py[inside] * width + px[inside], minlength=height * width)
    return count.reshape(height, width).astype(np.int32)
