# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The row loop of texture.morphology.dilate_binary, compiled."""

import numpy as np


def dilate_rows(const unsigned char[:, ::1] mask, const long long[::1] left, const long long[::1] right):
    """(h, w) uint8 0/1 mask; kernel row i (offset i - k // 2 from the anchor row) reaches columns
    x + left[i] .. x + right[i] (empty when right < left) -> (h, w) uint8 0/1."""
    cdef Py_ssize_t h = mask.shape[0], w = mask.shape[1], k = left.shape[0], half = k // 2
    cdef Py_ssize_t x, y, i, yy, a, b
    prefix_array = np.zeros((h, w + 1), np.int32)
    out_array = np.zeros((h, w), np.uint8)
    cdef int[:, ::1] prefix = prefix_array
    cdef unsigned char[:, ::1] out = out_array
    with nogil:
        for y in range(h):
            for x in range(w):
                prefix[y, x + 1] = prefix[y, x] + (mask[y, x] != 0)
        for y in range(h):
            for x in range(w):
                for i in range(k):
                    yy = y + i - half
                    if yy < 0 or yy >= h or right[i] < left[i]:
                        continue
                    a = x + left[i] if x + left[i] > 0 else 0
                    b = x + right[i] if x + right[i] < w - 1 else w - 1
                    if b >= a and prefix[yy, b + 1] > prefix[yy, a]:
                        out[y, x] = 1
                        break
    return out_array
