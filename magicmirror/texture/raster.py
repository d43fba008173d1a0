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


def _barycentric(corners: np.ndarray, tri: np.ndarray, px: np.ndarray, py: np.ndarray):
    """(k, 3) barycentric coordinates of pixel centres in their triangles; NaN-free for degenerate ones."""
    a, b, c = corners[tri, 0], corners[tri, 1], corners[tri, 2]
    qx, qy = px + 0.5, py + 0.5
    v0x, v0y = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    v1x, v1y = c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]
    det = v0x * v1y - v1x * v0y
    safe = np.where(np.abs(det) > 1e-12, det, np.inf)
    wx, wy = qx - a[:, 0], qy - a[:, 1]
    beta = (wx * v1y - v1x * wy) / safe
    gamma = (v0x * wy - wx * v0y) / safe
    return np.stack([1.0 - beta - gamma, beta, gamma], axis=1)


def rasterize(points: np.ndarray, triangles: np.ndarray, width: int, height: int,
              depth: np.ndarray | None = None, eps: float = 1e-6) -> Raster:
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
    zc = None if depth is None else np.asarray(depth, np.float64)[triangles]
    for tri, px, py in _candidates(corners, width, height):
        bary = _barycentric(corners, tri, px, py)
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
    count = np.zeros(height * width, np.int64)
    for tri, px, py in _candidates(corners, width, height):
        inside = (_barycentric(corners, tri, px, py) > 1e-4).all(axis=1)
        count += np.bincount(py[inside] * width + px[inside], minlength=height * width)
    return count.reshape(height, width).astype(np.int32)
