"""The per-face result of perception, and the rotated square region the landmark model looks at."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Mesh points standing in for the detector's 6 keypoints when a face is tracked, not detected:
# the two eye centres (each the mean of its corners), nose tip, mouth centre, the two tragions.
# Order follows the detector: the image-left eye first (the subject's right in a non-mirrored photo).
KEYPOINT_LANDMARKS = ((33, 133), (362, 263), (1, 1), (13, 14), (234, 234), (454, 454))


@dataclass
class Face:
    """One face in one image.

    score: face-detector confidence in [0, 1] (for a tracked face, that of the detection that
      started the track); bbox: (4,) float32 x0, y0, x1, y1 image pixels, the landmarks' extent;
    keypoints: (6, 2) float32 image pixels (eyes, nose tip, mouth, tragions; image-left first);
    landmarks: (468, 3) float32, x and y in image pixels, z in pixels on the x scale, relative,
      negative towards the camera (docs/conventions.md); presence: landmark model's face-presence
      probability in [0, 1]; iris_offsets: {"L" | "R": (2,) perception.eyes.iris_offset} where the
      iris model ran on this face's track (VideoFaceTracker), else None.
    """

    score: float
    bbox: np.ndarray
    keypoints: np.ndarray
    landmarks: np.ndarray
    presence: float
    iris_offsets: dict | None = None

    @property
    def area(self) -> float:
        """bbox area in square pixels."""
        return float(max(self.bbox[2] - self.bbox[0], 0) * max(self.bbox[3] - self.bbox[1], 0))


def keypoints_from_landmarks(landmarks: np.ndarray) -> np.ndarray:
    """(468, 3) landmarks -> (6, 2) float32 keypoints in the detector's order."""
    idx = np.asarray(KEYPOINT_LANDMARKS)
    return ((landmarks[idx[:, 0], :2] + landmarks[idx[:, 1], :2]) * 0.5).astype(np.float32)


def bbox_of(points: np.ndarray) -> np.ndarray:
    """(n, >=2) points -> (4,) float32 x0, y0, x1, y1."""
    lo = points[:, :2].min(axis=0)
    hi = points[:, :2].max(axis=0)
    return np.array([lo[0], lo[1], hi[0], hi[1]], np.float32)


@dataclass(frozen=True)
class Roi:
    """A rotated square in image pixels: centre (cx, cy), side length, angle in radians.

    The angle turns the square's x axis from the image's x axis towards its y axis (clockwise
    on screen, since y points down), so a face rolled by `angle` appears upright in the crop.
    """

    cx: float
    cy: float
    size: float
    angle: float

    def crop_to_image(self, crop_size: int) -> np.ndarray:
        """(2, 3) affine: continuous crop pixels of a crop_size² crop -> continuous image pixels."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        k = self.size / crop_size
        a = np.array([[c, -s], [s, c]]) * k
        b = np.array([self.cx, self.cy]) - a @ np.array([crop_size, crop_size]) * 0.5
        return np.hstack([a, b[:, None]])


def roi_from_keypoints(center: np.ndarray, extent: float, left: np.ndarray, right: np.ndarray,
                       scale: float = 1.5) -> Roi:
    """Square ROI of side scale × extent around centre, rotated so the line left -> right is level."""
    d = np.asarray(right, float) - np.asarray(left, float)
    return Roi(float(center[0]), float(center[1]), float(scale * extent), float(np.arctan2(d[1], d[0])))


def roi_from_landmarks(landmarks: np.ndarray, scale: float = 1.5) -> Roi:
    """Tracking ROI from (468, >=2) landmarks: rotation from points 33 -> 263, extent of all points
    measured in the rotated frame (so a rolled face keeps its size), side scale × longer extent."""
    d = landmarks[263, :2] - landmarks[33, :2]
    angle = float(np.arctan2(d[1], d[0]))
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, s], [-s, c]])  # image -> upright frame
    upright = landmarks[:, :2] @ rot.T
    lo, hi = upright.min(axis=0), upright.max(axis=0)
    centre = rot.T @ ((lo + hi) * 0.5)
    return Roi(float(centre[0]), float(centre[1]), float(scale * max(hi - lo)), angle)
