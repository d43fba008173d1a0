# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The per-triangle and per-pixel loops of texture.raster, compiled (float32 pixel arithmetic)."""

import numpy as np

from libc.math cimport fabs, floor


def triangle_setup(const double[:, :, ::1] corners, Py_ssize_t width, Py_ssize_t height):
    """Per triangle of (f, 3, 2) float64 pixel corners: (f, 2, 3) float32 beta and gamma as
    a x + b y + c of the pixel centre, and (f, 4) int64 its pixel bounding box x0, y0, x1, y1
    (inclusive; empty when x1 < x0). Degenerate triangles get beta = -1: nothing is drawn."""
    cdef Py_ssize_t f = corners.shape[0], t, axis, limit
    coef_array = np.empty((f, 2, 3), np.float32)
    boxes_array = np.empty((f, 4), np.int64)
    cdef float[:, :, ::1] coef = coef_array
    cdef long long[:, ::1] boxes = boxes_array
    cdef double ax, ay, v0x, v0y, v1x, v1y, det, inv, lo, hi, c0, c1, c2
    cdef long long start, stop
    with nogil:
        for t in range(f):
            ax, ay = corners[t, 0, 0], corners[t, 0, 1]
            v0x, v0y = corners[t, 1, 0] - ax, corners[t, 1, 1] - ay
            v1x, v1y = corners[t, 2, 0] - ax, corners[t, 2, 1] - ay
            det = v0x * v1y - v1x * v0y
            inv = 1.0 / det if fabs(det) > 1e-12 else 0.0
            # beta = ((x - ax) v1y - v1x (y - ay)) / det; gamma = (v0x (y - ay) - (x - ax) v0y) / det
            coef[t, 0, 0] = <float>(v1y * inv)
            coef[t, 0, 1] = <float>(-v1x * inv)
            coef[t, 0, 2] = <float>((-ax * v1y + v1x * ay) * inv) if inv != 0.0 else -1.0
            coef[t, 1, 0] = <float>(-v0y * inv)
            coef[t, 1, 1] = <float>(v0x * inv)
            coef[t, 1, 2] = <float>((ax * v0y - v0x * ay) * inv)
            for axis in range(2):
                limit = width - 1 if axis == 0 else height - 1
                c0, c1, c2 = corners[t, 0, axis], corners[t, 1, axis], corners[t, 2, axis]
                lo = c0 if c0 <= c1 else c1
                lo = lo if lo <= c2 else c2
                hi = c0 if c0 >= c1 else c1
                hi = hi if hi >= c2 else c2
                start = <long long>floor(lo - 0.5) + 1
                stop = <long long>floor(hi - 0.5)
                boxes[t, axis] = start if start > 0 else 0
                boxes[t, 2 + axis] = stop if stop < limit else limit
    return coef_array, boxes_array


def draw_triangles(const float[:, :, ::1] coef, const long long[:, ::1] boxes, const double[:, ::1] zc,
                   Py_ssize_t width, float floor_, int[::1] tri_img, float[:, ::1] bary_img, float[::1] z_img):
    """Draw every triangle in order into the flat buffers; a pixel is covered when its three
    barycentrics are >= floor_ (float32). zc (f, 3) corner depths, or (0, 3): the last triangle wins."""
    cdef Py_ssize_t t, x, y, p
    cdef float b0, b1, b2, g0, g1, g2, qx, qy, beta, gamma, alpha, z
    cdef float half = 0.5, one = 1.0  # float32 operands: the arithmetic stays in float32
    cdef bint with_depth = zc.shape[0] > 0
    with nogil:
        for t in range(coef.shape[0]):
            b0, b1, b2 = coef[t, 0, 0], coef[t, 0, 1], coef[t, 0, 2]
            g0, g1, g2 = coef[t, 1, 0], coef[t, 1, 1], coef[t, 1, 2]
            for y in range(boxes[t, 1], boxes[t, 3] + 1):
                qy = <float>y + half
                for x in range(boxes[t, 0], boxes[t, 2] + 1):
                    qx = <float>x + half
                    beta = b0 * qx + b1 * qy + b2
                    gamma = g0 * qx + g1 * qy + g2
                    alpha = one - beta - gamma
                    if alpha < floor_ or beta < floor_ or gamma < floor_:
                        continue
                    p = y * width + x
                    if with_depth:
                        z = <float>(zc[t, 0] * <double>alpha + zc[t, 1] * <double>beta + zc[t, 2] * <double>gamma)
                        if not z <= z_img[p]:
                            continue
                        z_img[p] = z
                    tri_img[p] = <int>t
                    bary_img[p, 0] = alpha
                    bary_img[p, 1] = beta
                    bary_img[p, 2] = gamma


def count_coverage(const float[:, :, ::1] coef, const long long[:, ::1] boxes, Py_ssize_t width,
                   int[::1] counts):
    """Add 1 to counts[pixel] for every triangle whose barycentrics there all exceed 1e-4."""
    cdef Py_ssize_t t, x, y
    cdef float qx, qy, beta, gamma
    cdef float floor_ = 1e-4, half = 0.5, one = 1.0
    with nogil:
        for t in range(coef.shape[0]):
            for y in range(boxes[t, 1], boxes[t, 3] + 1):
                qy = <float>y + half
                for x in range(boxes[t, 0], boxes[t, 2] + 1):
                    qx = <float>x + half
                    beta = coef[t, 0, 0] * qx + coef[t, 0, 1] * qy + coef[t, 0, 2]
                    gamma = coef[t, 1, 0] * qx + coef[t, 1, 1] * qy + coef[t, 1, 2]
                    if one - beta - gamma > floor_ and beta > floor_ and gamma > floor_:
                        counts[y * width + x] += 1
