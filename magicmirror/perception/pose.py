"""Head pose from 2D landmarks against a face model's canonical 3D landmarks (perspective-n-point).

Frames as in docs/conventions.md: canonical points in the model frame (cm, +Y up, +Z out of the
face, +X to the subject's left); the pose (R, t) maps model to OpenCV camera frame,
X_cam = R @ X_model + t, t in cm; a frontal face has R ≈ diag(1, -1, -1).
"""

from __future__ import annotations

import cv2
import numpy as np

from magicmirror.errors import InputError


def head_pose(landmarks: np.ndarray, canonical: np.ndarray, K: np.ndarray,
              indices: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(468, >=2) landmarks in image pixels, (468, 3) canonical cm, K (3, 3) -> (R (3, 3), t (3,) cm).

    Solves PnP on the landmarks' x, y (SQPnP for a global start, then Levenberg-Marquardt on the
    reprojection error); indices restricts it to a subset (e.g. rigid points). The canonical shape is
    not the person's, so t carries the scale mismatch: its depth is right to the size ratio.
    """
    idx = np.arange(len(canonical)) if indices is None else np.asarray(indices)
    obj = np.ascontiguousarray(canonical[idx], dtype=np.float64)
    img = np.ascontiguousarray(landmarks[idx, :2], dtype=np.float64)
    if len(obj) < 6 or not np.isfinite(img).all():
        raise InputError("head pose needs at least 6 finite landmarks")
    # K is in our continuous image frame (u = fx X / Z + cx, as ViewCamera.project), so no shift.
    K = np.asarray(K, np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        raise InputError("head pose: PnP found no solution for these landmarks")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, None, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    return R, tvec.reshape(3)
