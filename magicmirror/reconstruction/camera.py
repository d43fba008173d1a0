"""A pinhole view camera: intrinsics K and pose (R, t) mapping the model frame to the camera frame.

Frames and units as in docs/conventions.md: model frame in cm, OpenCV camera frame, image pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ViewCamera:
    """K (3, 3) float64 pixels; R (3, 3); t (3,) cm; width, height in pixels of the view's image."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    width: int
    height: int

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) model-frame cm -> (..., 3) camera-frame cm."""
        return points @ self.R.T + self.t

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 3) model-frame cm -> ((..., 2) image pixels, (...,) depth cm along +Z)."""
        cam = self.to_camera(points)
        z = cam[..., 2]
        uv = cam[..., :2] / z[..., None] * np.diag(self.K)[:2] + self.K[:2, 2]
        return uv, z

    def view_direction(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) model-frame points -> (..., 3) unit vectors from each point to the camera centre, model frame."""
        centre = -self.R.T @ self.t
        d = centre - points
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def to_dict(self) -> dict:
        return {"K": self.K.tolist(), "R": self.R.tolist(), "t": self.t.tolist(),
                "width": self.width, "height": self.height}

    @classmethod
    def from_dict(cls, d: dict) -> ViewCamera:
        return cls(np.asarray(d["K"], float), np.asarray(d["R"], float), np.asarray(d["t"], float),
                   int(d["width"]), int(d["height"]))
