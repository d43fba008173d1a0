"""Index facts about MediaPipe's 468-point face mesh that the tracker and its checks use.

Indices are MediaPipe's (face_mesh_connections.py in the mediapipe wheel, Apache-2.0); "left" is the
subject's left (docs/conventions.md), which MediaPipe also calls LEFT.
"""

from __future__ import annotations

import numpy as np

from magicmirror.perception import topology

N_LANDMARKS = 468

# FACEMESH_FACE_OVAL: the silhouette contour; these points slide along the cheek as the head turns,
# so they are not fixed surface points and get a lower weight in E_fea.
FACE_OVAL = tuple(sorted(topology.FACE_OVAL))

# the lid margins, corners included (perception.eyes re-draws all but the corners with the iris model)
EYELIDS = tuple(topology.EYELIDS_R + topology.EYELIDS_L)
EYE_HALOS = tuple(topology.EYE_HALOS_R + topology.EYE_HALOS_L)

EYE_OUTER_R, EYE_OUTER_L = 33, 263           # outer eye corners: the inter-ocular distance (IOD)
EYE_INNER_R, EYE_INNER_L = 133, 362
LID_UPPER_R, LID_LOWER_R = (159, 158, 160), (145, 153, 144)
LID_UPPER_L, LID_LOWER_L = (386, 385, 387), (374, 380, 373)
LIP_INNER_UPPER, LIP_INNER_LOWER = 13, 14
MOUTH_CORNER_R, MOUTH_CORNER_L = 61, 291


def reliability_weights(n: int, oval_weight: float, eyelid_weight: float = 1.0,
                        halo_weight: float = 1.0) -> np.ndarray:
    """(n,) float64 per-landmark weights for E_fea: 1, oval_weight on the face-oval contour,
    eyelid_weight on the lid margins (EYELIDS) and halo_weight on the rings around them (EYE_HALOS).

    A landmark set other than MediaPipe's 468 (a stand-in model) gets uniform weights."""
    c = np.ones(n)
    if n == N_LANDMARKS:
        c[list(FACE_OVAL)] = oval_weight
        c[list(EYELIDS)] = eyelid_weight
        c[list(EYE_HALOS)] = halo_weight
    return c


def interocular(points: np.ndarray) -> np.ndarray:
    """(..., 468, >=2) landmarks -> (...,) distance between the outer eye corners, same units."""
    d = points[..., EYE_OUTER_L, :2] - points[..., EYE_OUTER_R, :2]
    return np.linalg.norm(d, axis=-1)
