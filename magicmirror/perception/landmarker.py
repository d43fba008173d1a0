"""468 dense 3D face landmarks: detect faces, crop a rotation-aligned ROI, run the landmark model.

Landmark model (DESIGN.md, "Facts measured"): input 1×192×192×3 RGB in [0, 1]; output 1,404 floats,
468 × (x, y, z) in continuous crop pixels (z on the x scale, negative towards the camera), and a
face-presence logit. The ROI for a detection is a square of side 1.5 × the box's longer side around
the box centre, rotated so the eye keypoints are level.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from magicmirror.perception.detector import Detection, FaceDetector, weighted_nms
from magicmirror.perception.face import (
    Face,
    Roi,
    bbox_of,
    keypoints_from_landmarks,
    roi_from_keypoints,
    roi_from_landmarks,
)
from magicmirror.perception.litert import load_interpreter
from magicmirror.perception.topology import MESH_MIRROR

CROP = 192
NUM_LANDMARKS = 468


def crop_roi(image: np.ndarray, roi: Roi, size: int = CROP, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(h, w, 3) uint8 -> ((size, size, 3) uint8 crop, (2, 3) affine continuous crop px -> image px).

    scale: `image` is the frame reduced by this factor (a JPEG decoded at half size: frame px =
    scale × image px); roi and the affine are in frame pixels. Outside the image the crop is
    black, as the model saw in training.
    """
    m = roi.crop_to_image(size)
    # warpAffine samples at integer pixel centres; our frames put centres at +0.5.
    inv = m / scale if scale != 1.0 else m.copy()
    inv[:, 2] += inv[:, :2].sum(axis=1) * 0.5 - 0.5
    crop = cv2.warpAffine(image, inv, (size, size), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0))
    return crop, m


def check_rgb(image: np.ndarray) -> None:
    """ValueError unless image is a non-empty (h, w, 3) uint8 array (what magicmirror.media gives)."""
    if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3
            and image.shape[2] == 3 and image.shape[0] > 0 and image.shape[1] > 0):
        desc = f"{image.dtype} {image.shape}" if isinstance(image, np.ndarray) else type(image).__name__
        raise ValueError(f"expected a non-empty (h, w, 3) uint8 RGB image, got {desc}")


def detection_roi(det: Detection) -> Roi:
    """Landmark ROI of a detection: 1.5 × the box's longer side, eyes (keypoints 0 -> 1) level."""
    box = det.box
    centre = (box[:2] + box[2:]) * 0.5
    return roi_from_keypoints(centre, float(max(box[2] - box[0], box[3] - box[1])),
                              det.keypoints[0], det.keypoints[1])


class FaceLandmarker:
    """Faces and their 468 landmarks in still images; the building block of VideoFaceTracker.

    detectors: all run on every image and their detections are merged; the short-range model misses
    faces under about a tenth of the frame, which the full-range model finds. A LiteRT interpreter
    is not thread-safe: use one FaceLandmarker per thread (create_landmarker takes ~50 ms).
    eyes: an EyeLandmarker (perception.eyes) that VideoFaceTracker uses to re-draw the eyes, or None.
    """

    def __init__(self, landmark_model: str | Path | bytes, detectors: list[FaceDetector],
                 num_threads: int = 1, presence_threshold: float = 0.5, eyes=None):
        self._interp = load_interpreter(landmark_model, num_threads)
        self._input = self._interp.get_input_details()[0]["index"]
        outs = sorted(self._interp.get_output_details(), key=lambda d: int(np.prod(d["shape"])))
        self._presence, self._points = outs[0]["index"], outs[1]["index"]
        self.detectors = detectors
        self.presence_threshold = presence_threshold
        self.eyes = eyes

    def find_faces(self, image: np.ndarray) -> list[Detection]:
        """Detections of all detectors, overlapping ones (IoU > 0.3) merged to the best, best first."""
        check_rgb(image)
        found = [d for detector in self.detectors for d in detector.detect(image)]
        if len(self.detectors) < 2 or len(found) < 2:
            return found
        merged = weighted_nms(np.stack([d.box for d in found]), np.stack([d.keypoints for d in found]),
                              np.array([d.score for d in found]), iou_threshold=0.3, weighted=False)
        return [Detection(sc, bx, kp) for sc, bx, kp in merged]

    def _infer(self, crop: np.ndarray) -> tuple[np.ndarray, float]:
        """(192, 192, 3) uint8 crop -> ((468, 3) float32 crop pixels, presence logit)."""
        self._interp.set_tensor(self._input, (crop.astype(np.float32) * (1.0 / 255.0))[None])
        self._interp.invoke()
        raw = self._interp.get_tensor(self._points).reshape(NUM_LANDMARKS, 3)
        return raw, float(self._interp.get_tensor(self._presence).reshape(()))

    def landmarks_in_roi(self, image: np.ndarray, roi: Roi, mirror: bool = False,
                         scale: float = 1.0) -> tuple[np.ndarray, float]:
        """((468, 3) float32 landmarks in image pixels, presence probability) for one ROI.

        scale: image is the frame reduced by this factor; roi and landmarks are in frame pixels (crop_roi).
        mirror: also run on the left-right flipped crop and average the two (each point with its
        mirror twin, MESH_MIRROR); about 10% less error against annotations at twice the cost.
        """
        crop, m = crop_roi(image, roi, scale=scale)
        raw, logit = self._infer(crop)
        if mirror:
            flipped, logit2 = self._infer(np.ascontiguousarray(crop[:, ::-1]))
            flipped = flipped[MESH_MIRROR]
            flipped[:, 0] = CROP - flipped[:, 0]
            raw = (raw + flipped) * 0.5
            logit = (logit + logit2) * 0.5
        presence = 1.0 / (1.0 + np.exp(-np.clip(logit, -80.0, 80.0)))
        out = np.empty((NUM_LANDMARKS, 3), np.float32)
        out[:, :2] = raw[:, :2] @ m[:, :2].T + m[:, 2]
        out[:, 2] = raw[:, 2] * (roi.size / CROP)
        return out, float(presence)

    def face_in_roi(self, image: np.ndarray, roi: Roi, score: float, refine: int = 0,
                    mirror: bool = False, scale: float = 1.0) -> Face | None:
        """Landmarks in roi, re-cropped `refine` times around them; None when presence is low.
        scale: as landmarks_in_roi's."""
        landmarks, presence = self.landmarks_in_roi(image, roi, mirror, scale)
        for _ in range(refine):
            if presence < self.presence_threshold:
                break
            landmarks, presence = self.landmarks_in_roi(image, roi_from_landmarks(landmarks), mirror, scale)
        if presence < self.presence_threshold:
            return None
        return Face(score=score, bbox=bbox_of(landmarks), keypoints=keypoints_from_landmarks(landmarks),
                    landmarks=landmarks, presence=presence)

    def detect(self, image: np.ndarray, refine: int = 1, mirror: bool = True) -> list[Face]:
        """(h, w, 3) uint8 RGB -> every face with presence above threshold, largest first; [] if none.

        refine: extra landmark passes on a ROI re-fitted to the landmarks (as video mode does), which
        centres the crop better than the detector's box. mirror: see landmarks_in_roi. Still images
        can afford both (about 4 landmark inferences a face); video mode uses neither.
        """
        faces = []
        for det in self.find_faces(image):
            face = self.face_in_roi(image, detection_roi(det), det.score, refine=refine, mirror=mirror)
            if face is not None:
                faces.append(face)
        faces = _drop_duplicates(faces)
        faces.sort(key=lambda f: -f.area)
        return faces


def _drop_duplicates(faces: list[Face], iou_threshold: float = 0.5) -> list[Face]:
    """Two detections that converge on the same face after landmarking: keep the more confident."""
    kept: list[Face] = []
    for face in sorted(faces, key=lambda f: -f.presence * f.score):
        if all(_iou(face.bbox, k.bbox) <= iou_threshold for k in kept):
            kept.append(face)
    return kept


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    lo, hi = np.maximum(a[:2], b[:2]), np.minimum(a[2:], b[2:])
    inter = float(np.prod(np.clip(hi - lo, 0, None)))
    union = float(np.prod(a[2:] - a[:2]) + np.prod(b[2:] - b[:2])) - inter
    return inter / union if union > 0 else 0.0
