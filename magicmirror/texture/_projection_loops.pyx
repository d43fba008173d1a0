# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The per-texel pass of texture.projection.sample_view, compiled (float64, the rounding of the earlier
numba loop)."""

import numpy as np

from libc.math cimport sqrt


def view_texels(const double[:, ::1] points, const double[:, ::1] normals, const double[:, :] R,
                const double[:] t, const double[:] focal, const double[:] principal, const double[:] centre,
                Py_ssize_t w, Py_ssize_t h, const float[:, ::1] zbuf, double scale,
                const unsigned char[:, ::1] edges, double depth_tolerance, const unsigned char[:, ::1] support,
                double min_cosine):
    """Per texel of points, normals (m, 3) float64: its pixel (m, 2) float64 (camera.project), visible
    (m,) bool and the Eq. 5 score (m,) float32 (0 where not visible). Visible: inside the (h, w) image,
    z within depth_tolerance of the z-buffer zbuf (buffer px = image px * scale), not on edges (zbuf's
    shape, 0/1), facing the camera centre by more than min_cosine, and on support ((h, w) 0/1)."""
    cdef Py_ssize_t m = points.shape[0], zh = zbuf.shape[0], zw = zbuf.shape[1], k, bx, by, sx, sy
    cdef double p0, p1, p2, x, y, z, d0, d1, d2, n0, n1, n2, length, e0, e1, e2
    pix_array = np.empty((m, 2), np.float64)
    visible_array = np.zeros(m, np.bool_)
    score_array = np.zeros(m, np.float32)
    cdef double[:, ::1] pix = pix_array
    cdef unsigned char[::1] visible = visible_array.view(np.uint8)
    cdef float[::1] score = score_array
    with nogil:
        for k in range(m):
            p0, p1, p2 = points[k, 0], points[k, 1], points[k, 2]
            z = p0 * R[2, 0] + p1 * R[2, 1] + p2 * R[2, 2] + t[2]
            x = (p0 * R[0, 0] + p1 * R[0, 1] + p2 * R[0, 2] + t[0]) / z * focal[0] + principal[0]
            y = (p0 * R[1, 0] + p1 * R[1, 1] + p2 * R[1, 2] + t[1]) / z * focal[1] + principal[1]
            pix[k, 0] = x
            pix[k, 1] = y
            if not (x >= 0 and x < w and y >= 0 and y < h and z > 0):
                continue
            bx = <Py_ssize_t>(x * scale)
            by = <Py_ssize_t>(y * scale)
            bx = min(max(bx, 0), zw - 1)
            by = min(max(by, 0), zh - 1)
            if not (z <= <double>zbuf[by, bx] + depth_tolerance) or edges[by, bx]:
                continue
            d0, d1, d2 = centre[0] - p0, centre[1] - p1, centre[2] - p2
            length = sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            d0, d1, d2 = d0 / length, d1 / length, d2 / length
            n0, n1, n2 = normals[k, 0], normals[k, 1], normals[k, 2]
            if not (n0 * d0 + n1 * d1 + n2 * d2 > min_cosine):
                continue
            sx = min(<Py_ssize_t>x, w - 1)
            sy = min(<Py_ssize_t>y, h - 1)
            if not support[sy, sx]:
                continue
            visible[k] = 1
            e0, e1, e2 = n0 - d0, n1 - d1, n2 - d2
            score[k] = <float>(2.0 - sqrt(e0 * e0 + e1 * e1 + e2 * e2))
    return pix_array, visible_array, score_array
