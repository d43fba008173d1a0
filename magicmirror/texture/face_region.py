"""The face region whose texels the fill figure counts: mesh triangles seen from straight ahead
(orthographic view along -Z of the model frame) inside the face oval. Inner lips, nostrils and the
underside of the chin, which no frontal photo shows, are left out by the frontal z-buffer."""

from __future__ import annotations

import cv2
import numpy as np

from magicmirror.perception.topology import FACE_OVAL  # noqa: F401 (re-exported for callers)
from magicmirror.texture.raster import rasterize


def frontal_face_triangles(vertices: np.ndarray, triangles: np.ndarray, oval: np.ndarray | None = None,
                           resolution: int = 512) -> np.ndarray:
    """(f,) bool: triangles visible from the front (inside the polygon `oval` when given).

    vertices (n, 3) cm model frame; triangles (f, 3); oval (k, 3) cm, the face-oval landmarks in
    loop order (e.g. FaceModel.landmark_vertices(b0)[FACE_OVAL]).
    """
    vertices = np.asarray(vertices, np.float64)
    lo, hi = vertices[:, :2].min(axis=0), vertices[:, :2].max(axis=0)
    scale = (resolution - 1) / float(max(hi - lo))

    def to_pixels(p):
        return np.stack([(p[:, 0] - lo[0]) * scale, (hi[1] - p[:, 1]) * scale], axis=1)

    raster = rasterize(to_pixels(vertices), triangles, resolution, resolution, depth=-vertices[:, 2])
    inside = np.zeros((resolution, resolution), np.uint8)
    if oval is None:
        inside[:] = 1
    else:
        cv2.fillPoly(inside, [np.round(to_pixels(np.asarray(oval, np.float64)) - 0.5).astype(np.int32)], 1)
    hit = raster.triangle[(inside > 0) & raster.mask]
    out = np.zeros(len(triangles), bool)
    out[np.unique(hit)] = True
    return out
