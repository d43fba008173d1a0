"""Landmark features used by the translation losses and metrics (paper Fig. 9).

Indices are MediaPipe face-mesh points (0..467), taken from the contours in MediaPipe's
face_mesh_connections.py (Apache-2.0), ordered into closed rings. Left/right as the subject sees it.
"""

from __future__ import annotations

import numpy as np

from magicmirror.perception.topology import FACE_OVAL

# Closed polygons of Fig. 9 (b): the two eye contours and the outer lip contour. The outer lip is
# used rather than the inner one because the inner ring degenerates (zero-length edges) when the
# mouth is closed, which makes its angles undefined.
LEFT_EYE = (249, 390, 373, 374, 380, 381, 382, 362, 398, 384, 385, 386, 387, 388, 466, 263)
RIGHT_EYE = (7, 33, 246, 161, 160, 159, 158, 157, 173, 133, 155, 154, 153, 145, 144, 163)
OUTER_LIPS = (0, 37, 39, 40, 185, 61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291, 409, 270,
              269, 267)
INNER_LIPS = (13, 82, 81, 80, 191, 78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308, 415, 310,
              311, 312)
POLYGONS: tuple[tuple[int, ...], ...] = (LEFT_EYE, RIGHT_EYE, OUTER_LIPS)

LEFT_BROW = (276, 283, 282, 295, 285, 300, 293, 334, 296, 336)
RIGHT_BROW = (46, 53, 52, 65, 55, 70, 63, 105, 66, 107)
NOSE = (1, 2, 4, 5, 6, 19, 45, 48, 64, 94, 97, 98, 115, 168, 195, 197, 220, 275, 278, 294, 326,
        327, 344, 440)

# The landmark vertices of Fig. 9 (a) for L_exp (Eq. 13): every semantic contour point.
EXPRESSION_LANDMARKS: tuple[int, ...] = tuple(sorted(set(
    LEFT_EYE + RIGHT_EYE + OUTER_LIPS + INNER_LIPS + LEFT_BROW + RIGHT_BROW + NOSE + FACE_OVAL)))

# Anchor points for region-wise exaggeration (MediaPipe indices).
REGION_ANCHORS: dict[str, tuple[int, ...]] = {
    "nose": (1, 4, 5, 195),
    "chin": (152, 175, 199),
    "jaw": (172, 397, 136, 365),
    "forehead": (10, 151, 109, 338),
    "cheeks": (234, 454, 50, 280),
    "eyes": (159, 145, 386, 374),
    "mouth": (13, 14, 61, 291),
    "brows": (105, 334, 66, 296),
}


def polygon_angle_index() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(prev, centre, next) landmark indices, each (m,) int64, for every corner of the polygons."""
    prev, centre, nxt = [], [], []
    for ring in POLYGONS:
        r = np.asarray(ring)
        prev.append(np.roll(r, 1))
        centre.append(r)
        nxt.append(np.roll(r, -1))
    return np.concatenate(prev), np.concatenate(centre), np.concatenate(nxt)


def polygon_angles(landmarks: np.ndarray) -> np.ndarray:
    """Θ of Eq. 19: (..., 468, 3) landmarks (any units) -> (..., m) corner angles in radians."""
    p, c, n = polygon_angle_index()
    a = landmarks[..., p, :] - landmarks[..., c, :]
    b = landmarks[..., n, :] - landmarks[..., c, :]
    cos = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1) + 1e-9)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def landmark_gather(triangles: np.ndarray, landmark_triangles: np.ndarray,
                    landmark_barycentric: np.ndarray, which: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Vertex indices (m, 3) int64 and weights (m, 3) float32 giving landmarks `which` (default all
    468) as barycentric combinations of mesh vertices."""
    which = np.arange(468) if which is None else np.asarray(which)
    idx = triangles[landmark_triangles[which]].astype(np.int64)
    return idx, landmark_barycentric[which].astype(np.float32)
