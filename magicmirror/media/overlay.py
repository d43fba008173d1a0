"""Draw perception results on images for previews (landmarks as dots, the face box)."""

from __future__ import annotations

import cv2
import numpy as np


def draw_faces(image: np.ndarray, faces: list, radius: int | None = None) -> np.ndarray:
    """(h, w, 3) uint8 RGB and Faces -> a copy with each face's box and 468 landmarks drawn.

    Points are drawn at sub-pixel positions (4 fractional bits); the largest face is green, others
    yellow.
    """
    out = np.ascontiguousarray(image.copy())
    shift = 4
    for i, face in enumerate(faces):
        colour = (0, 255, 0) if i == 0 else (255, 220, 0)
        x0, y0, x1, y1 = (float(v) for v in face.bbox)
        r = radius or max(1, round((x1 - x0) / 150))
        cv2.rectangle(out, (round(x0), round(y0)), (round(x1), round(y1)), colour, max(1, r), cv2.LINE_AA)
        pts = np.round((face.landmarks[:, :2] - 0.5) * (1 << shift)).astype(np.int64)
        for x, y in pts:
            cv2.circle(out, (int(x), int(y)), r << shift, colour, -1, cv2.LINE_AA, shift)
    return out
