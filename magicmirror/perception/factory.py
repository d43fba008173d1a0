"""Builds perception objects from the cached model files, with explicit thread counts."""

from __future__ import annotations

from magicmirror.assets import model_path
from magicmirror.perception.detector import FULL_RANGE, SHORT_RANGE, FaceDetector
from magicmirror.perception.landmarker import FaceLandmarker


def create_landmarker(threads: int = 1, full_range: bool = True) -> FaceLandmarker:
    """FaceLandmarker on LiteRT with `threads` threads per model; ModelFilesMissing if not fetched."""
    detectors = [FaceDetector(model_path("face_detection_short_range.tflite"), SHORT_RANGE, threads)]
    if full_range:
        detectors.append(FaceDetector(model_path("face_detection_full_range.tflite"), FULL_RANGE, threads))
    return FaceLandmarker(model_path("face_landmark.tflite"), detectors, num_threads=threads)
