# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The coordinate-descent sweeps of tracking.lasso.box_lasso, compiled (about 20 ns a coordinate)."""

from libc.math cimport fabs


def shooting(const double[:, ::1] G, double[::1] grad, const double[::1] lam, double[::1] w,
             double lo, double hi, Py_ssize_t max_sweeps, double tol) -> int:
    """Sweeps over w (k,) in place from grad = G w - b (k,), also updated in place -> sweeps run."""
    cdef Py_ssize_t k = w.shape[0], i, j, sweeps = 0
    cdef double old, new, d, moved
    with nogil:
        while sweeps < max_sweeps:
            sweeps += 1
            moved = 0.0
            for j in range(k):
                old = w[j]
                new = old - (grad[j] + lam[j]) / G[j, j]
                if new < lo:
                    new = lo
                if new > hi:
                    new = hi
                d = new - old
                if d != 0.0:
                    w[j] = new
                    for i in range(k):
                        grad[i] += d * G[j, i]
                    if fabs(d) > moved:
                        moved = fabs(d)
            if moved < tol:
                break
    return sweeps
