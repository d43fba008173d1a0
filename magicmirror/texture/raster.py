"""Triangle rasterization: which triangle covers each pixel, with barycentrics.

One routine serves the three uses of the texture stage: triangles drawn in UV space (texel ->
surface point), the z-buffer of a view (pixel -> nearest surface) and the preview renderer.
Pixel centres are at integer + 0.5 (docs/conventions.md), so pixel (x, y) is covered when the
point (x + 0.5, y + 0.5) lies inside the triangle.

The per-pixel loop is compiled by numba: a triangle's bounding box is walked in float32, the
arithmetic (and so the covered pixels and barycentrics) of the earlier numpy version that drew
candidate pixels in batches, at a tenth of its time and without its batches' memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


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


@numba.njit(cache=True, nogil=True)
def _setup(corners, width, height):  # pragma: no cover - compiled
    """Per triangle of (f, 3, 2) float64 pixel corners: (f, 2, 3) float32 beta and gamma as
    a x + b y + c of the pixel centre, and (f, 4) int64 its pixel bounding box x0, y0, x1, y1
    (inclusive; empty when x1 < x0). Degenerate triangles get beta = -1: nothing is drawn."""
    f = corners.shape[0]
    coef = np.empty((f, 2, 3), np.float32)
    boxes = np.empty((f, 4), np.int64)
    for t in range(f):
        ax, ay = corners[t, 0, 0], corners[t, 0, 1]
        v0x, v0y = corners[t, 1, 0] - ax, corners[t, 1, 1] - ay
        v1x, v1y = corners[t, 2, 0] - ax, corners[t, 2, 1] - ay
        det = v0x * v1y - v1x * v0y
        inv = 1.0 / det if abs(det) > 1e-12 else 0.0
        # beta = ((x - ax) v1y - v1x (y - ay)) / det; gamma = (v0x (y - ay) - (x - ax) v0y) / det
        coef[t, 0, 0] = v1y * inv
        coef[t, 0, 1] = -v1x * inv
        coef[t, 0, 2] = (-ax * v1y + v1x * ay) * inv if inv != 0.0 else -1.0
        coef[t, 1, 0] = -v0y * inv
        coef[t, 1, 1] = v0x * inv
        coef[t, 1, 2] = (ax * v0y - v0x * ay) * inv
        for axis, limit in ((0, width - 1), (1, height - 1)):
            lo = min(corners[t, 0, axis], corners[t, 1, axis], corners[t, 2, axis])
            hi = max(corners[t, 0, axis], corners[t, 1, axis], corners[t, 2, axis])
            boxes[t, axis] = max(np.int64(np.floor(lo - 0.5)) + 1, 0)
            boxes[t, 2 + axis] = min(np.int64(np.floor(hi - 0.5)), limit)
    return coef, boxes


@numba.njit(cache=True, nogil=True)
def _draw(coef, boxes, zc, width, floor, tri_img, bary_img, z_img):  # pragma: no cover - compiled
    """Draw every triangle in order into the flat buffers; a pixel is covered when its three
    barycentrics are >= floor (float32). zc (f, 3) corner depths, or (0, 3): the last triangle wins."""
    half = np.float32(0.5)
    one = np.float32(1.0)
    with_depth = zc.shape[0] > 0
    for t in range(coef.shape[0]):
        b0, b1, b2 = coef[t, 0, 0], coef[t, 0, 1], coef[t, 0, 2]
        g0, g1, g2 = coef[t, 1, 0], coef[t, 1, 1], coef[t, 1, 2]
        for y in range(boxes[t, 1], boxes[t, 3] + 1):
            qy = np.float32(y) + half
            for x in range(boxes[t, 0], boxes[t, 2] + 1):
                qx = np.float32(x) + half
                beta = b0 * qx + b1 * qy + b2
                gamma = g0 * qx + g1 * qy + g2
                alpha = one - beta - gamma
                if alpha < floor or beta < floor or gamma < floor:
                    continue
                p = y * width + x
                if with_depth:
                    z = np.float32(zc[t, 0] * np.float64(alpha) + zc[t, 1] * np.float64(beta)
                                   + zc[t, 2] * np.float64(gamma))
                    if not z <= z_img[p]:
                        continue
                    z_img[p] = z
                tri_img[p] = t
                bary_img[p, 0] = alpha
                bary_img[p, 1] = beta
                bary_img[p, 2] = gamma


@numba.njit(cache=True, nogil=True)
def _count(coef, boxes, width, count):  # pragma: no cover - compiled
    """Add 1 to count[pixel] for every triangle whose barycentrics there all exceed 1e-4."""
    half = np.float32(0.5)
    one = np.float32(1.0)
    floor = np.float32(1e-4)
    for t in range(coef.shape[0]):
        for y in range(boxes[t, 1], boxes[t, 3] + 1):
            qy = np.float32(y) + half
            for x in range(boxes[t, 0], boxes[t, 2] + 1):
                qx = np.float32(x) + half
                beta = coef[t, 0, 0] * qx + coef[t, 0, 1] * qy + coef[t, 0, 2]
                gamma = coef[t, 1, 0] * qx + coef[t, 1, 1] * qy + coef[t, 1, 2]
                if one - beta - gamma > floor and beta > floor and gamma > floor:
                    count[y * width + x] += 1


def rasterize(points: np.ndarray, triangles: np.ndarray, width: int, height: int,
              depth: np.ndarray | None = None, eps: float = 1e-5) -> Raster:
    """Draw triangles into a (height, width) grid.

    points:    (n, 2) float, pixel coordinates (x right, y down; pixel centres at +0.5).
    triangles: (f, 3) int indices into points; either winding.
    depth:     (n,) float per point, smaller = nearer; the nearest triangle wins each pixel (the
               later one on a tie). Without it, the last triangle drawn wins (use for
               non-overlapping UV layouts).
    eps:       barycentric tolerance; a small positive value closes cracks on shared edges.
    """
    points = np.asarray(points, np.float64)
    triangles = np.asarray(triangles, np.int64)
    tri_img = np.full(height * width, -1, np.int32)
    bary_img = np.zeros((height * width, 3), np.float32)
    z_img = np.full(height * width, np.inf, np.float32)
    if triangles.size:
        corners = points[triangles]
        zc = np.zeros((0, 3)) if depth is None else np.ascontiguousarray(np.asarray(depth, np.float64)[triangles])
        coef, boxes = _setup(corners, width, height)
        _draw(coef, boxes, zc, width, np.float32(-eps), tri_img, bary_img, z_img)
    if depth is None:
        z_img = np.where(tri_img >= 0, 0.0, np.inf).astype(np.float32)
    return Raster(tri_img.reshape(height, width), bary_img.reshape(height, width, 3), z_img.reshape(height, width))


def coverage_count(points: np.ndarray, triangles: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width) int32: how many triangles strictly cover each pixel centre (UV overlap test)."""
    points = np.asarray(points, np.float64)
    corners = points[np.asarray(triangles, np.int64)]
    count = np.zeros(height * width, np.int32)
    if len(corners):
        coef, boxes = _setup(corners, width, height)
        _count(coef, boxes, width, count)
    return count.reshape(height, width)
