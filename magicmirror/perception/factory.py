"""Builds perception objects from the cached model files (in model_dir), with explicit thread counts."""

from __future__ import annotations

from pathlib import Path

from magicmirror.assets import model_path
from magicmirror.perception.detector import FULL_RANGE, SHORT_RANGE, FaceDetector
from magicmirror.perception.eyes import EyeLandmarker
from magicmirror.perception.landmarker import FaceLandmarker
from magicmirror.perception.segmentation import PersonSegmenter


def create_landmarker(model_dir: Path, threads: int = 1, full_range: bool = True,
                      eyes: bool = True) -> FaceLandmarker:
    """FaceLandmarker on LiteRT with `threads` threads per model, with the iris model for video
    mode's eye refinement unless eyes=False; ModelFilesMissing if a model file is not fetched."""
    detectors = [FaceDetector(model_path("face_detection_short_range.tflite", model_dir), SHORT_RANGE, threads)]
    if full_range:
        detectors.append(FaceDetector(model_path("face_detection_full_range.tflite", model_dir), FULL_RANGE, threads))
    eye_model = EyeLandmarker(model_path("iris_landmark.tflite", model_dir), threads) if eyes else None
    return FaceLandmarker(model_path("face_landmark.tflite", model_dir), detectors, num_threads=threads, eyes=eye_model)


def create_segmenter(model_dir: Path, threads: int = 1) -> PersonSegmenter:
    """PersonSegmenter on LiteRT with `threads` threads; ModelFilesMissing if its model file is not fetched."""
    return PersonSegmenter(model_path("selfie_segmentation.tflite", model_dir), threads)
