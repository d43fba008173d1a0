"""Index facts about MediaPipe's 468 landmarks used by the fitting steps (from face_mesh_connections.py)."""

import numpy as np

from magicmirror.perception import topology

# Face oval (silhouette): these points slide over the surface as the head turns, so fits weight them less.
FACE_OVAL = np.array(sorted(topology.FACE_OVAL))
# Outer eye corners (subject's right, subject's left): inter-ocular distance as in 300-W's normalization.
EYE_OUTER = (33, 263)


def landmark_weights(oval_weight: float = 0.3) -> np.ndarray:
    """(468,) float64 weights: 1 for inner points, oval_weight on the face oval."""
    w = np.ones(468)
    w[FACE_OVAL] = oval_weight
    return w
