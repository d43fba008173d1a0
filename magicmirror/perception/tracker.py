"""Video mode: follow faces from frame to frame with one landmark inference per face per frame.

Each tracked face's next ROI comes from its current landmarks (rotation from points 33 -> 263, extent
of all points × 1.5). The detectors run on every frame while no face is tracked, and every
`search_every` frames while fewer than max_faces are: a search costs both detectors on the whole
frame (about 8× a tracked face's landmarks), and a face entering the frame is found within
search_every frames.

Eyes (when the landmarker has an EyeLandmarker): the iris model re-draws the lid margins but the
corners (perception.eyes). eyes_per_frame=2 refines both eyes on every frame; 1 (the default, so that
landmarks + eyes + the tracking fit stay within 5 ms a frame on one core) refines the eyes in turn
and moves the other one with the mesh: its refined points are the mesh's plus the offset
measured when it was last refined, one frame ago. A new track refines both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from magicmirror.perception.eyes import KEPT, SIDES, WRITTEN, iris_offset
from magicmirror.perception.face import Face, Roi, roi_from_landmarks
from magicmirror.perception.landmarker import FaceLandmarker, check_rgb, detection_roi


@dataclass
class _Track:
    """roi for the next frame; eye_offsets {side: (14, 2) refined − mesh px (eyes.WRITTEN) at its last
    refinement}; iris {side: (2,) eyes.iris_offset at its last refinement}; frames tracked so far."""

    roi: Roi
    score: float
    eye_offsets: dict | None = None
    frames: int = 0
    iris: dict | None = None


class VideoFaceTracker:
    """process(frame) -> the frame's faces, largest first. Holds state: one tracker per stream.

    max_faces: how many faces to follow; search_every: frames between searches for new faces while
    at least one is tracked (module docstring). No smoothing is applied: on a still face the
    frame-to-frame motion is about 0.3% of the inter-ocular distance already, and the tracking stage
    smooths its own parameters over time.
    """

    def __init__(self, landmarker: FaceLandmarker, max_faces: int = 1, eyes_per_frame: int = 1,
                 search_every: int = 30):
        if eyes_per_frame not in (1, 2):
            raise ValueError(f"eyes_per_frame must be 1 or 2, got {eyes_per_frame}")
        if search_every < 1:
            raise ValueError(f"search_every must be at least 1, got {search_every}")
        self.landmarker = landmarker
        self.max_faces = max_faces
        self.eyes_per_frame = eyes_per_frame
        self.search_every = search_every
        self._since_search = 0
        self._tracks: list[_Track] = []
        self.detections_run = 0
        self.landmark_runs = 0
        self.eye_runs = 0

    def reset(self) -> None:
        """Forget all tracks (a new stream, a cut)."""
        self._tracks = []
        self._since_search = 0

    def process(self, frame: np.ndarray) -> list[Face]:
        """(h, w, 3) uint8 RGB frame -> faces (landmarks as in Face), largest first; [] if none."""
        check_rgb(frame)
        faces: list[Face] = []
        kept: list[_Track] = []
        for track in self._tracks:
            face = self._landmark(frame, track.roi, track.score)
            if face is not None:
                faces.append(face)
                kept.append(self._refine_eyes(frame, face, track.score, track))
        self._since_search += 1
        if len(kept) < self.max_faces and (not kept or self._since_search >= self.search_every):
            self._since_search = 0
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
                    kept.append(self._refine_eyes(frame, face, det.score, None))
        order = sorted(range(len(faces)), key=lambda i: -faces[i].area)
        self._tracks = [kept[i] for i in order]
        return [faces[i] for i in order]

    def _refine_eyes(self, frame: np.ndarray, face: Face, score: float, track: _Track | None) -> _Track:
        """Refine face's eye points in place (module docstring) -> the track for the next frame;
        track: the face's track so far, None for a new one."""
        mesh = face.landmarks
        eyes = self.landmarker.eyes
        offsets = dict(track.eye_offsets or {}) if track is not None else {}
        iris = dict(track.iris or {}) if track is not None else {}
        frames = track.frames if track is not None else 0
        if eyes is not None:
            due = set(SIDES) if self.eyes_per_frame == 2 or not offsets else {"RL"[frames % 2]}
            refined = mesh.copy()
            for side, idx in WRITTEN.items():
                if side in due:
                    self.eye_runs += 1
                    contour, iris_points = eyes.eye(frame, mesh, side)
                    refined[idx, :2] = contour[KEPT]
                    offsets[side] = refined[idx, :2] - mesh[idx, :2]
                    iris[side] = iris_offset(contour, iris_points)
                else:
                    refined[idx, :2] = mesh[idx, :2] + offsets[side]
            face.landmarks = refined
            face.iris_offsets = dict(iris)
        return _Track(roi_from_landmarks(mesh), score, offsets or None, frames + 1, iris or None)

    def _landmark(self, frame: np.ndarray, roi: Roi, score: float) -> Face | None:
        self.landmark_runs += 1
        return self.landmarker.face_in_roi(frame, roi, score)


def _contains(box: np.ndarray, point: np.ndarray) -> bool:
    return bool(box[0] <= point[0] <= box[2] and box[1] <= point[1] <= box[3])
