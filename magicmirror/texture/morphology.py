"""Binary dilation by a large structuring element, the same pixels as cv2.dilate.

cv2.dilate visits every kernel pixel for every image pixel; a 100-pixel ellipse (a face's outline
grown by a tenth of its width in a 1024-pixel photo) costs it a fifth of a second. Here each
kernel row is one window test on the image row's prefix count, so a pixel costs at most one test
per kernel row and stops at the first row that reaches the mask.
"""

from __future__ import annotations

import numpy as np

from magicmirror.texture._dilate import dilate_rows


def dilate_binary(mask: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """cv2.dilate(mask, kernel) for a (h, w) uint8 0/1 mask and an odd-sized (k, k') uint8 kernel
    (anchor at its centre) whose rows are each one run of ones (rectangles, ellipses, crosses);
    outside the image counts as empty, as in cv2's default border."""
    kernel = np.asarray(kernel) != 0
    kh, kw = kernel.shape
    if kh % 2 == 0 or kw % 2 == 0:
        raise ValueError(f"kernel {kernel.shape}: odd sizes only (the anchor is its centre)")
    left = np.full(kh, 0, np.int64)
    right = np.full(kh, -1, np.int64)
    for i, row in enumerate(kernel):
        cols = np.flatnonzero(row)
        if len(cols):
            if cols[-1] - cols[0] + 1 != len(cols):
                raise ValueError(f"kernel row {i} is not one run of ones")
            left[i], right[i] = cols[0] - kw // 2, cols[-1] - kw // 2
    return dilate_rows(np.ascontiguousarray(mask, np.uint8), left, right)
