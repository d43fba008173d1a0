"""MediaPipe 468-point mesh -> the iBUG 68-point convention (300-W), for comparison with annotations
and for aligning other face models (ICT-FaceKit lists its 68 landmark vertices).

IBUG68_FROM_MESH[k] is the mesh point standing for iBUG point k (0-based: 0-16 jaw, 17-26 brows,
27-35 nose, 36-47 eyes, 48-67 mouth). IBUG68_OFFSETS[k] is the median residual from that mesh point
to the annotation, in the face's roll frame (x along mesh point 33 -> 263, y perpendicular, image
down for an upright face) in units of the 33-263 distance. Both were measured with `python -m
bench.perception_accuracy --fit-map` (fit_ibug68 below) on the 300-W, 300-VW and 300W-LP
annotations and dlib's 68-point predictions on PASCAL faces in ../shared/fixtures/faces/groundtruth;
the index alone is the closest mesh point to each annotated point on average, which is what a 3D
model alignment needs; the offsets absorb where the conventions differ (jaw, brows).
"""

from __future__ import annotations

import numpy as np

IBUG68_FROM_MESH = (
    127, 227, 177, 215, 172, 136, 149, 148, 152, 377, 378, 365, 397, 288, 401, 454, 356,
    70, 63, 105, 66, 55, 285, 296, 334, 293, 300,
    168, 197, 5, 4, 75, 97, 164, 326, 460,
    7, 160, 158, 155, 153, 144, 382, 385, 387, 249, 373, 380,
    61, 74, 72, 11, 302, 304, 291, 406, 314, 17, 84, 181, 146, 38, 13, 268, 375, 316, 15, 86,
)

IBUG68_OFFSETS = np.array([
    [-0.016, 0.021], [-0.009, 0.076], [-0.016, -0.028], [-0.018, 0.023], [-0.036, 0.012], [-0.003, 0.073],
    [-0.041, 0.058], [-0.066, 0.060], [-0.016, 0.084], [0.047, 0.062], [0.019, 0.058], [-0.012, 0.082],
    [0.036, 0.024], [0.039, -0.018], [0.035, -0.019], [0.026, 0.073], [0.035, 0.009],
    [-0.006, 0.034], [0.016, 0.014], [0.035, 0.015], [0.037, 0.018], [-0.008, -0.035],
    [0.005, -0.034], [-0.041, 0.028], [-0.036, 0.013], [-0.017, 0.017], [0.005, 0.042],
    [0.000, 0.044], [0.002, 0.006], [0.002, -0.013], [0.006, 0.027], [-0.007, 0.020],
    [0.003, 0.012], [-0.003, -0.012], [-0.006, 0.011], [-0.017, 0.022],
    [0.001, 0.011], [0.030, 0.022], [0.011, 0.029], [-0.006, 0.012], [-0.004, 0.012], [0.009, 0.010],
    [0.007, 0.010], [-0.011, 0.029], [-0.033, 0.025], [0.002, 0.014], [-0.009, 0.014], [0.011, 0.013],
    [-0.006, 0.030], [0.014, -0.009], [-0.003, -0.010], [-0.003, -0.010], [-0.003, -0.017], [-0.016, -0.006],
    [0.013, 0.022], [0.024, -0.040], [-0.002, 0.033], [-0.005, 0.029], [-0.009, 0.030], [-0.042, 0.023],
    [0.006, -0.010], [-0.014, 0.020], [-0.004, 0.018], [0.005, 0.020],
    [-0.003, -0.012], [0.004, 0.003], [-0.006, 0.002], [-0.018, -0.003],
], np.float32)
IBUG68_OFFSETS.setflags(write=False)


def roll_frame(landmarks: np.ndarray) -> tuple[np.ndarray, float]:
    """((2, 2) rows = the face's x and y axes in the image, eye-corner distance 33-263 in pixels)."""
    d = landmarks[263, :2] - landmarks[33, :2]
    scale = float(np.hypot(d[0], d[1]))
    ex = d / max(scale, 1e-9)
    return np.array([ex, [-ex[1], ex[0]]]), scale


def ibug68_points(landmarks: np.ndarray, offsets: np.ndarray | None = IBUG68_OFFSETS,
                  index: tuple[int, ...] | np.ndarray = IBUG68_FROM_MESH) -> np.ndarray:
    """(468, >=2) landmarks in image pixels -> (68, 2) float32 iBUG points in image pixels."""
    pts = landmarks[np.asarray(index), :2].astype(np.float64)
    if offsets is not None:
        axes, scale = roll_frame(landmarks)
        pts += (np.asarray(offsets, np.float64) * scale) @ axes
    return pts.astype(np.float32)


def fit_ibug68(landmarks: list[np.ndarray], annotations: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Measure the map from paired faces: landmarks (468, >=2) and annotations (68, 2), image pixels.

    Returns ((68,) intp index: the mesh point of least mean distance / inter-ocular distance to each
    annotated point; (68, 2) float32 offsets: median residual in the roll frame, see module doc).
    """
    cost = np.zeros((68, landmarks[0].shape[0]))
    for lm, gt in zip(landmarks, annotations, strict=True):
        iod = np.linalg.norm(gt[36] - gt[45])
        cost += np.linalg.norm(gt[:, None, :] - lm[None, :, :2], axis=2) / iod
    index = np.argmin(cost, axis=1)
    residuals = []
    for lm, gt in zip(landmarks, annotations, strict=True):
        axes, scale = roll_frame(lm)
        residuals.append((gt - lm[index, :2]) @ axes.T / scale)
    return index, np.median(residuals, axis=0).astype(np.float32)
