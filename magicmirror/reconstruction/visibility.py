"""Which mesh vertices each view sees: facing the camera, inside the image, not hidden (z-buffer)."""

from __future__ import annotations

import numpy as np

from magicmirror.reconstruction.camera import ViewCamera


def visible_vertices(vertices: np.ndarray, normals: np.ndarray, triangles: np.ndarray, camera: ViewCamera,
                     min_cos: float = 0.2, depth_tolerance: float = 0.4) -> np.ndarray:
    """(n, 3) cm model frame, (n, 3) unit normals, (f, 3) -> (n,) bool visible in `camera`.

    Occlusion uses a point-splat z-buffer whose cells are one median projected edge long, so the
    front surface covers every cell; a vertex is hidden when it lies more than depth_tolerance cm
    behind the nearest vertex in its cell. min_cos: smallest cosine between normal and view ray.
    """
    uv, z = camera.project(vertices)
    facing = np.einsum("nd,nd->n", normals, camera.view_direction(vertices)) > min_cos
    inside = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & (uv[:, 0] < camera.width) & (uv[:, 1] < camera.height)
    edges = np.linalg.norm(uv[triangles[:, 0]] - uv[triangles[:, 1]], axis=1)
    cell = max(float(np.median(edges)), 1.0)
    ij = np.floor(uv / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    key = ij[:, 1] * (ij[:, 0].max() + 1) + ij[:, 0]
    cand = facing & inside
    zmin = np.full(int(key.max()) + 1, np.inf)
    np.minimum.at(zmin, key[cand], z[cand])
    return cand & (z <= zmin[key] + depth_tolerance)
