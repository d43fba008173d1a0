"""MediaPipe's 468 landmarks on scikit-image's public-domain astronaut photo: the builtin pack's source.

Runs the LiteRT face-landmark model directly on a face crop that is refined from its own output (MediaPipe's
tracking ROI: eyes level,
box of all points x 1.5), which converges from a rough box in a few passes.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

# Rough face box on astronaut() (centre x, y, side in pixels); refined by the landmarks themselves.
_ROUGH_BOX = (225.0, 105.0, 150.0)
_INPUT = 192


def _crop(image: np.ndarray, centre: np.ndarray, side: float, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """(192, 192, 3) float32 crop in [0, 1] and the 2x3 affine crop->image."""
    c, s = np.cos(angle), np.sin(angle)
    scale = side / _INPUT
    # crop pixel (u, v) -> image: centre + R(angle) @ ((u, v) - 96) * scale
    m = np.array([[c * scale, -s * scale, 0.0], [s * scale, c * scale, 0.0]])
    m[:, 2] = centre - m[:, :2] @ np.array([_INPUT / 2, _INPUT / 2])
    crop = cv2.warpAffine(image, m, (_INPUT, _INPUT), flags=cv2.WARP_INVERSE_MAP | cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REPLICATE)
    return crop.astype(np.float32) / 255.0, m


def _run_litert(image: np.ndarray, model_dir: Path, passes: int = 4) -> np.ndarray:
    from ai_edge_litert.interpreter import Interpreter

    from magicmirror.assets import model_path

    interp = Interpreter(model_path=str(model_path("face_landmark.tflite", model_dir)), num_threads=1)
    interp.allocate_tensors()
    inp = interp.get_input_details()[0]["index"]
    outs = sorted(interp.get_output_details(), key=lambda d: -int(np.prod(d["shape"])))
    centre, side, angle = np.array(_ROUGH_BOX[:2]), _ROUGH_BOX[2], 0.0
    for _ in range(passes):
        crop, m = _crop(image, centre, side, angle)
        interp.set_tensor(inp, crop[None])
        interp.invoke()
        raw = interp.get_tensor(outs[0]["index"]).reshape(468, 3).astype(np.float64)
        scale = side / _INPUT
        xy = raw[:, :2] @ m[:, :2].T + m[:, 2]
        points = np.column_stack([xy, raw[:, 2] * scale])
        d = points[263, :2] - points[33, :2]
        angle = float(np.arctan2(d[1], d[0]))
        c, s = np.cos(-angle), np.sin(-angle)
        local = (points[:, :2] - points[:, :2].mean(0)) @ np.array([[c, -s], [s, c]]).T
        lo, hi = local.min(0), local.max(0)
        mid = (lo + hi) / 2
        centre = points[:, :2].mean(0) + mid @ np.array([[c, -s], [s, c]])
        side = float(max(hi - lo)) * 1.5
    return points.astype(np.float32)


def astronaut_landmarks(model_dir: Path) -> np.ndarray:
    """(468, 3) float32 landmarks on skimage.data.astronaut(): x, y image pixels; z pixels, negative
    towards the camera (docs/conventions.md, Landmarks). Runs its own fixed crop loop rather than the
    perception module's landmarker so that the builtin pack does not change when that one is tuned."""
    from skimage import data

    return _run_litert(data.astronaut(), model_dir)
