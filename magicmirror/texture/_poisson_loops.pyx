# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The full-size level of texture.poisson, compiled: the 4-neighbour stencil, the right-hand side and
Jacobi-PCG, matrix-free (float32 vectors, float64 sums: the rounding of the earlier numba loops)."""

import numpy as np


def neighbours(const long long[::1] nodes, Py_ssize_t h, Py_ssize_t w):
    """(m, 4) int64 node index of each node's left, right, up and down neighbour (-1 outside the
    domain); nodes (m,) int64 ascending flat texel indices of an (h, w) grid."""
    cdef Py_ssize_t m = nodes.shape[0], k, p, row, col
    lookup_array = np.full(h * w, -1, np.int64)
    nbr_array = np.full((m, 4), -1, np.int64)
    cdef long long[::1] lookup = lookup_array
    cdef long long[:, ::1] nbr = nbr_array
    with nogil:
        for k in range(m):
            lookup[nodes[k]] = k
        for k in range(m):
            p = nodes[k]
            row = p // w
            col = p - row * w
            if col > 0:
                nbr[k, 0] = lookup[p - 1]
            if col < w - 1:
                nbr[k, 1] = lookup[p + 1]
            if row > 0:
                nbr[k, 2] = lookup[p - w]
            if row < h - 1:
                nbr[k, 3] = lookup[p + w]
    return nbr_array


def screened_rhs(const float[:, :, ::1] colour, const long long[::1] lab, const long long[::1] nodes,
                 const long long[:, ::1] nbr, const double[::1] template, double lam):
    """b = incidence^T g + lam f: each edge (p, q) pushes +g into q and -g into p, with g the gradient
    of the view chosen on both sides, the mean of the two views' gradients across a seam, 0 next to
    unseen texels; f the chosen colour, the template where unseen. colour (v, h * w, 3) float32,
    lab (h * w,) int64 view per texel (-1 unseen) -> (b, f), each (m, 3) float32."""
    cdef Py_ssize_t m = nodes.shape[0], k, kq, c, side
    cdef long long p, q, lp, lq
    cdef float g, half = 0.5
    acc_array = np.zeros((m, 3), np.float64)
    f_array = np.empty((m, 3), np.float32)
    rhs_array = np.empty((m, 3), np.float32)
    cdef double[:, ::1] acc = acc_array
    cdef float[:, ::1] f = f_array
    cdef float[:, ::1] rhs = rhs_array
    with nogil:
        for k in range(m):
            p = nodes[k]
            lp = lab[p]
            for c in range(3):
                f[k, c] = colour[lp, p, c] if lp >= 0 else <float>template[c]
            for side in range(1, 4, 2):  # the right and down neighbours: each edge once
                kq = nbr[k, side]
                if kq < 0:
                    continue
                q = nodes[kq]
                lq = lab[q]
                if lp < 0 or lq < 0:
                    continue
                for c in range(3):
                    g = colour[lp, q, c] - colour[lp, p, c]
                    if lq != lp:
                        g = half * (g + (colour[lq, q, c] - colour[lq, p, c]))
                    acc[kq, c] += g
                    acc[k, c] -= g
        for k in range(m):
            for c in range(3):
                rhs[k, c] = <float>(acc[k, c] + lam * <double>f[k, c])
    return rhs_array, f_array


cdef void _apply(const long long[:, ::1] nbr, const float[::1] diag, const float[:, ::1] x, float[:, ::1] out,
                 double[::1] dots) noexcept nogil:
    """out = A x for the stencil A; dots[c] = x[:, c] . (A x)[:, c]."""
    cdef Py_ssize_t k, c, j
    cdef float s
    for c in range(x.shape[1]):
        dots[c] = 0.0
    for k in range(x.shape[0]):
        for c in range(x.shape[1]):
            s = diag[k] * x[k, c]
            for j in range(4):
                if nbr[k, j] >= 0:
                    s -= x[nbr[k, j], c]
            out[k, c] = s
            dots[c] += <float>(x[k, c] * s)


def pcg(const long long[:, ::1] nbr, const float[::1] diag, const float[:, ::1] b, float[:, ::1] x,
        Py_ssize_t iterations):
    """Jacobi-preconditioned conjugate gradients for the stencil A (diagonal diag (n,), every
    off-diagonal entry -1 at nbr (n, 4)) on (n, k) float32 right-hand sides at once; x (n, k) float32,
    the initial guess, is updated in place."""
    cdef Py_ssize_t n = x.shape[0], k = x.shape[1], i, c, it
    r_array = np.empty((n, k), np.float32)
    z_array = np.empty((n, k), np.float32)
    d_array = np.empty((n, k), np.float32)
    ad_array = np.empty((n, k), np.float32)
    sums = np.zeros((4, k), np.float64)
    steps = np.empty((2, k), np.float32)
    cdef float[:, ::1] r = r_array, z = z_array, d = d_array, ad = ad_array
    cdef double[::1] rz = sums[0], rz_new = sums[1], d_ad = sums[2], scratch = sums[3]
    cdef float[::1] step = steps[0], beta = steps[1]
    cdef double denominator
    with nogil:
        _apply(nbr, diag, x, r, scratch)
        for c in range(k):
            rz[c] = 0.0
        for i in range(n):
            for c in range(k):
                r[i, c] = b[i, c] - r[i, c]
                z[i, c] = r[i, c] / diag[i]
                rz[c] += <float>(r[i, c] * z[i, c])
        for i in range(n):
            for c in range(k):
                d[i, c] = z[i, c]
        for it in range(iterations):
            _apply(nbr, diag, d, ad, d_ad)
            for c in range(k):
                denominator = d_ad[c] if not d_ad[c] < 1e-30 else 1e-30  # np.maximum: NaN stays NaN
                step[c] = <float>(rz[c] / denominator)
                rz_new[c] = 0.0
            for i in range(n):
                for c in range(k):
                    x[i, c] += step[c] * d[i, c]
                    r[i, c] -= step[c] * ad[i, c]
                    z[i, c] = r[i, c] / diag[i]
                    rz_new[c] += <float>(r[i, c] * z[i, c])
            for c in range(k):
                denominator = rz[c] if not rz[c] < 1e-30 else 1e-30
                beta[c] = <float>(rz_new[c] / denominator)
            for i in range(n):
                for c in range(k):
                    d[i, c] = z[i, c] + beta[c] * d[i, c]
            for c in range(k):
                rz[c] = rz_new[c]
