"""Video mode: follow faces from frame to frame with one landmark inference per face per frame.

Each tracked face's next ROI comes from its current landmarks (rotation from points 33 -> 263, extent
of all points × 1.5); the detectors run only when fewer than max_faces faces are tracked, which for
a steady single face means on the first frame and after the landmark model's presence drops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from magicmirror.perception.face import Face, Roi, roi_from_landmarks
from magicmirror.perception.landmarker import FaceLandmarker, check_rgb, detection_roi


@dataclass
class _Track:
    roi: Roi
    score: float


class VideoFaceTracker:
    """process(frame) -> the frame's faces, largest first. Holds state: one tracker per stream.

    max_faces: how many faces to follow; detection runs on every frame that has fewer tracked
    (so keep it 1 for a webcam). No smoothing is applied: on a still face the frame-to-frame
    motion is about 0.3% of the inter-ocular distance already, and the tracking stage smooths
    its own parameters over time.
    """

    def __init__(self, landmarker: FaceLandmarker, max_faces: int = 1):
        self.landmarker = landmarker
        self.max_faces = max_faces
        self._tracks: list[_Track] = []
        self.detections_run = 0
        self.landmark_runs = 0

    def reset(self) -> None:
        """Forget all tracks (a new stream, a cut)."""
        self._tracks = []

    def process(self, frame: np.ndarray) -> list[Face]:
        """(h, w, 3) uint8 RGB frame -> faces (landmarks as in Face), largest first; [] if none."""
        check_rgb(frame)
        faces: list[Face] = []
        kept: list[_Track] = []
        for track in self._tracks:
            face = self._landmark(frame, track.roi, track.score)
            if face is not None:
                faces.append(face)
                kept.append(_Track(roi_from_landmarks(face.landmarks), track.score))
        if len(kept) < self.max_faces:
            self.detections_run += 1
            for det in self.landmarker.find_faces(frame):
                if len(kept) >= self.max_faces:
                    break
                centre = (det.box[:2] + det.box[2:]) * 0.5
                if any(_contains(f.bbox, centre) for f in faces):
                    continue  # already tracked
                face = self._landmark(frame, detection_roi(det), det.score)
                if face is not None and not any(_contains(f.bbox, face.landmarks[1, :2]) for f in faces):
                    faces.append(face)
                    kept.append(_Track(roi_from_landmarks(face.landmarks), det.score))
        order = sorted(range(len(faces)), key=lambda i: -faces[i].area)
        self._tracks = [kept[i] for i in order]
        return [faces[i] for i in order]

    def _landmark(self, frame: np.ndarray, roi: Roi, score: float) -> Face | None:
        self.landmark_runs += 1
        return self.landmarker.face_in_roi(frame, roi, score)


def _contains(box: np.ndarray, point: np.ndarray) -> bool:
    return bool(box[0] <= point[0] <= box[2] and box[1] <= point[1] <= box[3])
