"""Which mesh vertices each view sees: facing the camera, inside the image, not hidden (z-buffer)."""

from __future__ import annotations

import numpy as np

from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture.raster import rasterize


def visible_vertices(vertices: np.ndarray, normals: np.ndarray, triangles: np.ndarray, camera: ViewCamera,
                     min_cos: float = 0.2, depth_tolerance: float = 0.3, edge_px: float = 2.0) -> np.ndarray:
    """(n, 3) cm model frame, (n, 3) unit normals, (f, 3) -> (n,) bool visible in `camera`.

    Occlusion: the mesh is rasterized with depth at a scale where the median projected edge is
    edge_px pixels; a vertex is hidden when the surface at its pixel is more than depth_tolerance cm
    nearer. min_cos: smallest cosine between normal and view ray.
    """
    uv, z = camera.project(vertices)
    facing = np.einsum("nd,nd->n", normals, camera.view_direction(vertices)) > min_cos
    inside = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & (uv[:, 0] < camera.width) & (uv[:, 1] < camera.height)
    cand = facing & inside
    if not cand.any():
        return cand
    edges = np.linalg.norm(uv[triangles[:, 0]] - uv[triangles[:, 1]], axis=1)
    scale = edge_px / max(float(np.median(edges)), 1e-6)
    lo = uv[cand].min(axis=0) - 2.0
    pts = (uv - lo) * scale
    size = np.ceil(pts[cand].max(axis=0) + 2.0).astype(int)
    keep = (z[triangles] > 0).all(axis=1)
    depth = rasterize(pts, triangles[keep], int(size[0]), int(size[1]), depth=z).depth
    ij = np.clip(np.floor(pts).astype(int), 0, size - 1)
    surface = depth[ij[:, 1], ij[:, 0]]
    return cand & (z <= surface + depth_tolerance)
