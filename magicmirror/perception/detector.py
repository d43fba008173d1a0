"""MediaPipe BlazeFace detectors (short range 128², full range 192²) run with LiteRT.

Tensor formats (DESIGN.md, "Facts measured"): input 1×S×S×3 RGB in [-1, 1], the frame letterboxed
into a centred square; outputs per anchor 16 regressors (box centre offset, box size, 6 keypoints,
all in input pixels relative to the anchor centre) and one logit. Anchors are unit-size cells with
centres (i + 0.5) / grid, several per cell, in row-major cell order.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from magicmirror.perception.litert import load_interpreter


@dataclass(frozen=True)
class DetectorSpec:
    """input_size: S; grids: ((cells per side, anchors per cell), ...) in output order."""

    input_size: int
    grids: tuple[tuple[int, int], ...]
    score_threshold: float = 0.5
    iou_threshold: float = 0.3


SHORT_RANGE = DetectorSpec(128, ((16, 2), (8, 6)))
FULL_RANGE = DetectorSpec(192, ((48, 1),))


@dataclass
class Detection:
    """score in [0, 1]; box (4,) float32 x0, y0, x1, y1 image pixels; keypoints (6, 2) float32 image
    pixels: image-left eye, image-right eye, nose tip, mouth centre, image-left tragion, image-right."""

    score: float
    box: np.ndarray
    keypoints: np.ndarray


def make_anchors(grids: tuple[tuple[int, int], ...]) -> np.ndarray:
    """(n, 2) float32 anchor centres in [0, 1] of the input square, in the model's output order."""
    parts = []
    for cells, per_cell in grids:
        centres = (np.arange(cells, dtype=np.float32) + 0.5) / cells
        yy, xx = np.meshgrid(centres, centres, indexing="ij")
        xy = np.stack([xx.ravel(), yy.ravel()], axis=1)
        parts.append(np.repeat(xy, per_cell, axis=0))
    return np.concatenate(parts)


def weighted_nms(boxes: np.ndarray, keypoints: np.ndarray, scores: np.ndarray,
                 iou_threshold: float, weighted: bool = True) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """MediaPipe's weighted suppression: each cluster (IoU > threshold with its best box) becomes
    the score-weighted mean of its boxes and keypoints, keeping the best score (weighted=False:
    the best box itself, for merging different detectors whose boxes are not calibrated alike).

    boxes (n, 4) x0, y0, x1, y1; keypoints (n, k, 2); scores (n,). Returns [(score, box, kps)]
    in descending score order.
    """
    order = np.argsort(-scores)
    boxes, keypoints, scores = boxes[order], keypoints[order], scores[order]
    areas = np.prod(np.clip(boxes[:, 2:] - boxes[:, :2], 0, None), axis=1)
    alive = np.ones(len(scores), bool)
    out = []
    for i in range(len(scores)):
        if not alive[i]:
            continue
        lo = np.maximum(boxes[i, :2], boxes[:, :2])
        hi = np.minimum(boxes[i, 2:], boxes[:, 2:])
        inter = np.prod(np.clip(hi - lo, 0, None), axis=1)
        iou = inter / np.maximum(areas[i] + areas - inter, 1e-12)
        members = alive & (iou > iou_threshold)
        members[i] = True
        if weighted:
            w = scores[members] / scores[members].sum()
            out.append((float(scores[i]), w @ boxes[members], np.tensordot(w, keypoints[members], axes=1)))
        else:
            out.append((float(scores[i]), boxes[i], keypoints[i]))
        alive &= ~members
    return out


class FaceDetector:
    """One BlazeFace model. detect(image) -> detections in image pixels, best first."""

    def __init__(self, model: str | Path | bytes, spec: DetectorSpec, num_threads: int = 1):
        self._interp = load_interpreter(model, num_threads)
        self.spec = spec
        self._anchors = make_anchors(spec.grids)
        self._input = self._interp.get_input_details()[0]["index"]
        outs = sorted(self._interp.get_output_details(), key=lambda d: d["shape"][-1])
        self._logits, self._regressors = outs[0]["index"], outs[1]["index"]
        n = len(self._anchors)
        if self._interp.get_tensor(self._regressors).shape[1] != n:
            raise ValueError(f"detector output does not match the {n} anchors of {spec}")

    def letterbox(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(h, w, 3) uint8 RGB -> ((S, S, 3) float32 in [-1, 1], (2, 3) affine input px -> image px)."""
        size = self.spec.input_size
        h, w = image.shape[:2]
        scale = size / max(h, w)
        nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
        interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
        small = cv2.resize(image, (nw, nh), interpolation=interp)
        left, top = (size - nw) // 2, (size - nh) // 2
        square = cv2.copyMakeBorder(small, top, size - nh - top, left, size - nw - left,
                                    cv2.BORDER_CONSTANT, value=(0, 0, 0))
        tensor = square.astype(np.float32) * (2.0 / 255.0) - 1.0
        sx, sy = w / nw, h / nh
        to_image = np.array([[sx, 0.0, -left * sx], [0.0, sy, -top * sy]])
        return tensor, to_image

    def detect(self, image: np.ndarray) -> list[Detection]:
        """(h, w, 3) uint8 RGB -> detections above the score threshold, merged, best first."""
        tensor, to_image = self.letterbox(image)
        self._interp.set_tensor(self._input, tensor[None])
        self._interp.invoke()
        logits = self._interp.get_tensor(self._logits).reshape(-1)
        scores = 1.0 / (1.0 + np.exp(-np.clip(logits, -80.0, 80.0)))
        keep = np.flatnonzero(scores >= self.spec.score_threshold)
        if keep.size == 0:
            return []
        raw = self._interp.get_tensor(self._regressors)[0, keep]
        size = float(self.spec.input_size)
        centres = self._anchors[keep] * size  # input pixels
        pts = raw[:, 4:].reshape(-1, 6, 2) + centres[:, None, :]
        mid = raw[:, :2] + centres
        half = raw[:, 2:4] * 0.5
        boxes = np.concatenate([mid - half, mid + half], axis=1)
        a, b = to_image[:, :2].diagonal(), to_image[:, 2]
        boxes = boxes * np.tile(a, 2) + np.tile(b, 2)
        pts = pts * a + b
        merged = weighted_nms(boxes, pts, scores[keep], self.spec.iou_threshold)
        return [Detection(s, bx.astype(np.float32), kp.astype(np.float32)) for s, bx, kp in merged]
