"""The frame conventions of docs/conventions.md in code: the frontal pose, an unknown camera's
intrinsics and the display Euler angles. Everything that needs one of these imports it from here."""

from __future__ import annotations

import numpy as np

# R of a face looking straight into the camera: model frame (+Y up, +Z out of the face) -> OpenCV.
FRONTAL = np.diag([1.0, -1.0, -1.0])


def default_camera(width: int, height: int, focal: float | None = None) -> np.ndarray:
    """(3, 3) float64 intrinsics of an unknown camera: focal `focal` px (default: the image width,
    about 53° across it, between a webcam and a phone), principal point at the image centre."""
    f = float(focal or width)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


def head_euler_degrees(R: np.ndarray) -> tuple[float, float, float]:
    """(yaw about Y, pitch about X, roll about Z) in degrees, for display, of a head pose R (3, 3,
    model -> camera) relative to FRONTAL: R = FRONTAL · Ry(yaw) · Rx(pitch) · Rz(roll)."""
    H = FRONTAL @ R
    yaw = np.arctan2(H[0, 2], H[2, 2])
    pitch = np.arcsin(np.clip(-H[1, 2], -1.0, 1.0))
    roll = np.arctan2(H[1, 0], H[1, 1])
    return float(np.degrees(yaw)), float(np.degrees(pitch)), float(np.degrees(roll))
