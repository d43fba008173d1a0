"""Index facts about MediaPipe's 468 landmarks used by the fitting steps (from face_mesh_connections.py)."""

import numpy as np

# Face oval (silhouette): these points slide over the surface as the head turns, so fits weight them less.
FACE_OVAL = np.array([10, 21, 54, 58, 67, 93, 103, 109, 127, 132, 136, 148, 149, 150, 152, 162, 172, 176, 234,
                      251, 284, 288, 297, 323, 332, 338, 356, 361, 365, 377, 378, 379, 389, 397, 400, 454])
# Outer eye corners (subject's right, subject's left): inter-ocular distance as in 300-W's normalization.
EYE_OUTER = (33, 263)


def landmark_weights(oval_weight: float = 0.3) -> np.ndarray:
    """(468,) float64 weights: 1 for inner points, oval_weight on the face oval."""
    w = np.ones(468)
    w[FACE_OVAL] = oval_weight
    return w
