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

eye_still (with eyes_per_frame=1): an eye whose mesh lid points have moved less than this, in eye
widths (corner to corner) and in the eye's own frame, since its last refinement is not due: its
offset carries on, as the other eye's does every other frame. The mesh's lids follow a blink by a
quarter of the aperture (perception.eyes), far above the threshold, so a blink still refines; a
still eye costs nothing until `eye_max_age` frames have passed (the iris model's gaze, which the
lids do not show, is then at most that many frames old).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from magicmirror.perception.detector import Detection
from magicmirror.perception.eyes import CROP as EYE_CROP
from magicmirror.perception.eyes import KEPT, ROI_SCALE, SIDES, WRITTEN, eye_roi, iris_offset
from magicmirror.perception.face import Face, Roi, roi_from_landmarks
from magicmirror.perception.landmarker import CROP, FaceLandmarker, check_rgb, detection_roi

# A still mesh eye moves by 0.002 eye widths from frame to frame (median; 99th percentile 0.012), and
# by 0.03 over a blink on liveportrait d18. The mesh hardly shows a cheek raise that the iris model
# sees (d18's smile takes the refined lower lid to 18 % of its resting depth): at 0.012 and 6
# frames the right one stopped at 40 %; 0.008 and 4 frames keeps it (18 %), running the iris model
# on 0.55-0.59 eyes a frame against 1.0 (d3, d18), eyeBlink correlations of bench.tracking within
# their phase noise (which eye is refined when moves them by up to 0.05 on d18).
EYE_STILL = 0.008  # eye widths; 0: every eye is due in turn
EYE_MAX_AGE = 4  # frames


@dataclass
class _Track:
    """roi for the next frame; eye_offsets {side: (14, 2) refined − mesh px (eyes.WRITTEN) at its last
    refinement}; iris {side: (2,) eyes.iris_offset at its last refinement}; frames tracked so far;
    eye_shapes {side: (14, 2) eye_shape of the mesh at its last refinement}; refined_at {side: the
    frame count then}; eye_size the smaller eye ROI's side in frame px (None without eyes)."""

    roi: Roi
    score: float
    eye_offsets: dict | None = None
    frames: int = 0
    iris: dict | None = None
    eye_shapes: dict | None = None
    refined_at: dict | None = None
    eye_size: float | None = None


def eye_shape(mesh: np.ndarray, side: str, roi: Roi | None = None) -> np.ndarray:
    """(14, 2) the mesh's lid points (eyes.WRITTEN) of one eye in its own frame: from the corners'
    midpoint, rotated so the corners are level, in eye widths (corner to corner); roi: eye_roi(mesh, side)."""
    roi = roi or eye_roi(mesh, side)
    c, s = np.cos(roi.angle), np.sin(roi.angle)
    rel = mesh[WRITTEN[side], :2] - np.array([roi.cx, roi.cy], np.float32)
    return (rel @ np.array([[c, -s], [s, c]], np.float32)) * np.float32(ROI_SCALE / max(roi.size, 1e-6))


class VideoFaceTracker:
    """process(frame) -> the frame's faces, largest first. Holds state: one tracker per stream.

    max_faces: how many faces to follow; search_every: frames between searches for new faces while
    at least one is tracked (module docstring). No smoothing is applied: on a still face the
    frame-to-frame motion is about 0.3% of the inter-ocular distance already, and the tracking stage
    smooths its own parameters over time.
    """

    def __init__(self, landmarker: FaceLandmarker, max_faces: int = 1, eyes_per_frame: int = 1,
                 search_every: int = 30, eye_still: float = EYE_STILL, eye_max_age: int = EYE_MAX_AGE):
        if eyes_per_frame not in (1, 2):
            raise ValueError(f"eyes_per_frame must be 1 or 2, got {eyes_per_frame}")
        if search_every < 1:
            raise ValueError(f"search_every must be at least 1, got {search_every}")
        self.landmarker = landmarker
        self.max_faces = max_faces
        self.eyes_per_frame = eyes_per_frame
        self.search_every = search_every
        self.eye_still, self.eye_max_age = eye_still, eye_max_age
        self._since_search = 0
        self._tracks: list[_Track] = []
        self.detections_run = 0
        self.landmark_runs = 0
        self.eye_runs = 0

    def reset(self) -> None:
        """Forget all tracks (a new stream, a cut)."""
        self._tracks = []
        self._since_search = 0

    def max_scale(self) -> float:
        """How many times smaller the next frame may be with every tracked face's crops still at
        their model's input resolution or more (a face ROI over CROP px, an eye ROI over EYE_CROP
        px, after the reduction); 1.0 while no face is tracked or a search of the whole frame is due."""
        if not self._tracks or self._search_due(len(self._tracks), self._since_search + 1):
            return 1.0
        sides = [s for t in self._tracks for s in (t.roi.size / CROP,
                                                    *(() if t.eye_size is None else (t.eye_size / EYE_CROP,)))]
        return max(1.0, min(sides))

    def reduction(self) -> int:
        """2 where the next frame may be decoded at half size (process's scale), by max_scale; else 1."""
        return 2 if self.max_scale() >= 2.0 else 1

    def process(self, frame: np.ndarray, scale: float = 1.0) -> list[Face]:
        """(h, w, 3) uint8 RGB frame -> faces (landmarks as in Face), largest first; [] if none.

        scale: frame is the stream's frame reduced by this factor (a JPEG decoded at half size, see
        reduction()); landmarks, tracks and faces stay in the stream's frame pixels."""
        check_rgb(frame)
        faces: list[Face] = []
        kept: list[_Track] = []
        for track in self._tracks:
            face = self._landmark(frame, track.roi, track.score, scale)
            if face is not None:
                faces.append(face)
                kept.append(self._refine_eyes(frame, face, track.score, track, scale))
        self._since_search += 1
        if self._search_due(len(kept), self._since_search):
            self._since_search = 0
            self.detections_run += 1
            for det in self.landmarker.find_faces(frame):
                if len(kept) >= self.max_faces:
                    break
                if scale != 1.0:
                    det = Detection(det.score, det.box * np.float32(scale), det.keypoints * np.float32(scale))
                centre = (det.box[:2] + det.box[2:]) * 0.5
                if any(_contains(f.bbox, centre) for f in faces):
                    continue  # already tracked
                face = self._landmark(frame, detection_roi(det), det.score, scale)
                if face is not None and not any(_contains(f.bbox, face.landmarks[1, :2]) for f in faces):
                    faces.append(face)
                    kept.append(self._refine_eyes(frame, face, det.score, None, scale))
        order = sorted(range(len(faces)), key=lambda i: -faces[i].area)
        self._tracks = [kept[i] for i in order]
        return [faces[i] for i in order]

    def _search_due(self, tracked: int, since_search: int) -> bool:
        """Whether the detector looks for faces on a frame with `tracked` faces kept and
        `since_search` frames since its last search: always with none, every search_every frames
        while fewer than max_faces are tracked."""
        return tracked < self.max_faces and (tracked == 0 or since_search >= self.search_every)

    def _refine_eyes(self, frame: np.ndarray, face: Face, score: float, track: _Track | None,
                     scale: float = 1.0) -> _Track:
        """Refine face's eye points in place (module docstring) -> the track for the next frame;
        track: the face's track so far, None for a new one."""
        mesh = face.landmarks
        eyes = self.landmarker.eyes
        offsets = dict(track.eye_offsets or {}) if track is not None else {}
        iris = dict(track.iris or {}) if track is not None else {}
        shapes = dict(track.eye_shapes or {}) if track is not None else {}
        refined_at = dict(track.refined_at or {}) if track is not None else {}
        frames = track.frames if track is not None else 0
        rois = {side: eye_roi(mesh, side) for side in SIDES} if eyes is not None else {}
        now = {side: eye_shape(mesh, side, roi) for side, roi in rois.items()} if self.eye_still > 0 else {}
        if eyes is not None:
            due = self._due_eyes(now, frames, offsets, shapes, refined_at)
            refined = mesh.copy()
            for side, idx in WRITTEN.items():
                if side in due:
                    self.eye_runs += 1
                    contour, iris_points = eyes.eye(frame, mesh, side, scale)
                    refined[idx, :2] = contour[KEPT]
                    offsets[side] = refined[idx, :2] - mesh[idx, :2]
                    iris[side] = iris_offset(contour, iris_points)
                    refined_at[side] = frames
                    if now:
                        shapes[side] = now[side]
                else:
                    refined[idx, :2] = mesh[idx, :2] + offsets[side]
            face.landmarks = refined
            face.iris_offsets = dict(iris)
        eye_size = min(roi.size for roi in rois.values()) if rois else None
        return _Track(roi_from_landmarks(mesh), score, offsets or None, frames + 1, iris or None,
                      shapes or None, refined_at or None, eye_size)

    def _due_eyes(self, now: dict, frames: int, offsets: dict, shapes: dict, refined_at: dict) -> set[str]:
        """The sides the iris model sees this frame (module docstring): both on a new track or with
        eyes_per_frame=2; else one in turn, or with eye_still the least recently refined of those
        that moved (now: {side: this frame's eye_shape} against shapes) or have aged, if any."""
        if self.eyes_per_frame == 2 or not offsets:
            return set(SIDES)
        if self.eye_still <= 0:
            return {"RL"[frames % 2]}
        waiting = [side for side in SIDES if frames - refined_at[side] >= self.eye_max_age
                   or float(np.abs(now[side] - shapes[side]).max()) >= self.eye_still]
        return {min(waiting, key=lambda side: refined_at[side])} if waiting else set()

    def _landmark(self, frame: np.ndarray, roi: Roi, score: float, scale: float) -> Face | None:
        self.landmark_runs += 1
        return self.landmarker.face_in_roi(frame, roi, score, scale=scale)


def _contains(box: np.ndarray, point: np.ndarray) -> bool:
    return bool(box[0] <= point[0] <= box[2] and box[1] <= point[1] <= box[3])
