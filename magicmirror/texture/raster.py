"""Triangle rasterization: which triangle covers each pixel, with barycentrics.

One routine serves the three uses of the texture stage: triangles drawn in UV space (texel ->
surface point), the z-buffer of a view (pixel -> nearest surface) and the preview renderer.
Pixel centres are at integer + 0.5 (docs/conventions.md), so pixel (x, y) is covered when the
point (x + 0.5, y + 0.5) lies inside the triangle.

The per-pixel loop is compiled (_raster_loops.pyx, Cython): a triangle's bounding box is walked in float32, the
arithmetic (and so the covered pixels and barycentrics) of the earlier numpy version that drew
candidate pixels in batches, at a tenth of its time and without its batches' memory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from magicmirror.texture._raster_loops import count_coverage, draw_triangles, triangle_setup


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
        coef, boxes = triangle_setup(corners, width, height)
        draw_triangles(coef, boxes, zc, width, -eps, tri_img, bary_img, z_img)  # compared in float32
    if depth is None:
        z_img = np.where(tri_img >= 0, 0.0, np.inf).astype(np.float32)
    return Raster(tri_img.reshape(height, width), bary_img.reshape(height, width, 3), z_img.reshape(height, width))


def coverage_count(points: np.ndarray, triangles: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width) int32: how many triangles strictly cover each pixel centre (UV overlap test)."""
    points = np.asarray(points, np.float64)
    corners = points[np.asarray(triangles, np.int64)]
    count = np.zeros(height * width, np.int32)
    if len(corners):
        coef, boxes = triangle_setup(corners, width, height)
        count_coverage(coef, boxes, width, count)
    return count.reshape(height, width)
