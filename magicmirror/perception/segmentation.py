"""Person segmentation: MediaPipe's selfie model gives each pixel's probability of being the person.

selfie_segmentation.tflite (from the mediapipe==0.10.21 wheel) takes a 1×256×256×3 RGB image in
[0, 1] and returns 1×256×256×1 person probability. Like MediaPipe's own graph the photo is
stretched to the square (no letterbox: a padded border reads as background and shrinks the person),
and the probability is resized back bilinearly. On phone photos the person includes hair and neck
and leaves out the wall behind. About 6 ms of one core per image plus the two resizes.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.perception.litert import load_interpreter

SIZE = 256


class PersonSegmenter:
    """`segmenter(image)`: (H, W, 3) uint8 RGB -> (H, W) float32 person probability in [0, 1].

    Not thread-safe (one per thread, like FaceLandmarker)."""

    def __init__(self, model: str | Path | bytes, num_threads: int = 1):
        self._interp = load_interpreter(model, num_threads)
        self._input = self._interp.get_input_details()[0]["index"]
        self._output = self._interp.get_output_details()[0]["index"]

    def __call__(self, image: np.ndarray) -> np.ndarray:
        image = np.asarray(image)
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8 or min(image.shape[:2]) < 1:
            raise InputError(f"person segmentation needs an (H, W, 3) uint8 RGB image, got {image.dtype} "
                             f"{image.shape}")
        h, w = image.shape[:2]
        shrink = cv2.INTER_AREA if min(h, w) > SIZE else cv2.INTER_LINEAR
        square = cv2.resize(image, (SIZE, SIZE), interpolation=shrink)
        self._interp.set_tensor(self._input, (square.astype(np.float32) * (1.0 / 255.0))[None])
        self._interp.invoke()
        prob = self._interp.get_tensor(self._output)[0, :, :, 0].astype(np.float32)
        full = cv2.resize(prob, (w, h), interpolation=cv2.INTER_LINEAR)
        return np.clip(full, 0.0, 1.0)
