# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The up-sampling of proxy-level graph outputs to the full mesh (translation.serving), compiled:
scipy's sparse product took 0.36 ms for ICT's 9,409 × 7 operator, this loop ~0.03 ms."""

import numpy as np


def up_sample(const long long[:, ::1] index, const float[:, ::1] weight, const float[:, ::1] values,
              double scale, const float[:, ::1] base):
    """base + scale · U values, U[i] = Σ_w weight[i, w] · row index[i, w]: index, weight (n, w),
    values (m, 3), base (n, 3) -> (n, 3) float32."""
    n = index.shape[0]
    out = np.empty((n, 3), np.float32)
    cdef float[:, ::1] o = out
    cdef Py_ssize_t i, k, j, width = index.shape[1]
    cdef double ax, ay, az, w
    with nogil:
        for i in range(n):
            ax = ay = az = 0.0
            for k in range(width):
                w = weight[i, k]
                j = index[i, k]
                ax = ax + w * values[j, 0]
                ay = ay + w * values[j, 1]
                az = az + w * values[j, 2]
            o[i, 0] = <float>(base[i, 0] + scale * ax)
            o[i, 1] = <float>(base[i, 1] + scale * ay)
            o[i, 2] = <float>(base[i, 2] + scale * az)
    return out
