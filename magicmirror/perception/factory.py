"""Builds perception objects from the cached model files, with explicit thread counts."""

from __future__ import annotations

from magicmirror.assets import model_path
from magicmirror.perception.detector import FULL_RANGE, SHORT_RANGE, FaceDetector
from magicmirror.perception.eyes import EyeLandmarker
from magicmirror.perception.landmarker import FaceLandmarker
from magicmirror.perception.segmentation import PersonSegmenter


def create_landmarker(threads: int = 1, full_range: bool = True, eyes: bool = True) -> FaceLandmarker:
    """FaceLandmarker on LiteRT with `threads` threads per model, with the iris model for video
    mode's eye refinement unless eyes=False; ModelFilesMissing if a model file is not fetched."""
    detectors = [FaceDetector(model_path("face_detection_short_range.tflite"), SHORT_RANGE, threads)]
    if full_range:
        detectors.append(FaceDetector(model_path("face_detection_full_range.tflite"), FULL_RANGE, threads))
    eye_model = EyeLandmarker(model_path("iris_landmark.tflite"), threads) if eyes else None
    return FaceLandmarker(model_path("face_landmark.tflite"), detectors, num_threads=threads, eyes=eye_model)


def create_segmenter(threads: int = 1) -> PersonSegmenter:
    """PersonSegmenter on LiteRT with `threads` threads; ModelFilesMissing if its model file is not fetched."""
    return PersonSegmenter(model_path("selfie_segmentation.tflite"), threads)
