# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""MeshGuard's per-frame clean-path test and the fold and edge limits (translation.smoothing), compiled:
one pass each, no temporaries."""

from libc.math cimport INFINITY, fabs, sqrt

# Coordinates float32 or float64 (computed in double), indices int32: the ICT mesh's vertices,
# triangles and edges then fit a core's cache, which the int64 / float64 copies did not.
ctypedef fused real:
    float
    double


def path_is_clean(const real[:, ::1] x, const real[:, ::1] y, double s, const int[:, ::1] triangles,
                  const int[:, ::1] edges, double max_ratio_sq) -> bool:
    """Whether x + s'(y − x), s' in [0, s], keeps every edge within max_ratio_sq (squared) of its
    length on x and folds no triangle of x that has an orientation; x, y (n, 3) float64."""
    cdef Py_ssize_t failing
    with nogil:
        failing = _failing(x, y, s, triangles, edges, max_ratio_sq, NULL)
    return failing == 0


def mark_failing(const real[:, ::1] x, const real[:, ::1] y, double s, const int[:, ::1] triangles,
                 const int[:, ::1] edges, double max_ratio_sq, unsigned char[::1] mark) -> int:
    """path_is_clean's test of every element: sets mark (n,) to 1 at the vertices of each edge and
    triangle that fails it; returns how many failed."""
    cdef Py_ssize_t failing
    with nogil:
        failing = _failing(x, y, s, triangles, edges, max_ratio_sq, &mark[0])
    return failing


cdef Py_ssize_t _failing(const real[:, ::1] x, const real[:, ::1] y, double s, const int[:, ::1] triangles,
                         const int[:, ::1] edges, double max_ratio_sq, unsigned char* mark) noexcept nogil:
    """The count of edges longer than max_ratio_sq (squared) × their length on x somewhere on
    x + s'(y − x), s' in [0, s], and of triangles of x with an orientation that fold there; with
    mark NULL it stops at the first, else it sets mark to 1 at their vertices."""
    cdef Py_ssize_t k, a, t, i, j, p, q, r, failing = 0
    cdef double ee, gg, e, g
    cdef double e1x, e1y, e1z, e2x, e2y, e2z, f1x, f1y, f1z, f2x, f2y, f2z, nx, ny, nz, bx, by, bz, aa, b, c
    for k in range(edges.shape[0]):
        i, j = edges[k, 0], edges[k, 1]
        ee = 0.0
        gg = 0.0
        for a in range(3):
            e = <double>x[j, a] - <double>x[i, a]
            g = e + s * ((<double>y[j, a] - <double>y[i, a]) - e)
            ee += e * e
            gg += g * g
        if gg > max_ratio_sq * ee:  # a squared length is convex in s': longest at an end
            failing += 1
            if mark == NULL:
                return failing
            mark[i] = 1
            mark[j] = 1
    for t in range(triangles.shape[0]):
        p, q, r = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        e1x, e1y, e1z = <double>x[q, 0] - <double>x[p, 0], <double>x[q, 1] - <double>x[p, 1], <double>x[q, 2] - <double>x[p, 2]
        e2x, e2y, e2z = <double>x[r, 0] - <double>x[p, 0], <double>x[r, 1] - <double>x[p, 1], <double>x[r, 2] - <double>x[p, 2]
        f1x, f1y, f1z = <double>y[q, 0] - <double>y[p, 0] - e1x, <double>y[q, 1] - <double>y[p, 1] - e1y, <double>y[q, 2] - <double>y[p, 2] - e1z
        f2x, f2y, f2z = <double>y[r, 0] - <double>y[p, 0] - e2x, <double>y[r, 1] - <double>y[p, 1] - e2y, <double>y[r, 2] - <double>y[p, 2] - e2z
        nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
        aa = nx * nx + ny * ny + nz * nz
        if aa <= 0.0:
            continue  # a degenerate triangle of x has no orientation to lose (fold_limit's rule)
        bx = e1y * f2z - e1z * f2y + f1y * e2z - f1z * e2y
        by = e1z * f2x - e1x * f2z + f1z * e2x - f1x * e2z
        bz = e1x * f2y - e1y * f2x + f1x * e2y - f1y * e2x
        b = bx * nx + by * ny + bz * nz
        c = (f1y * f2z - f1z * f2y) * nx + (f1z * f2x - f1x * f2z) * ny + (f1x * f2y - f1y * f2x) * nz
        # the vertex of a convex q within (0, s) may reach zero before the end does
        if aa + s * (b + s * c) <= 0.0 or (c > 0.0 and -b > 0.0 and -b < 2.0 * c * s and 4.0 * aa * c - b * b <= 0.0):
            failing += 1
            if mark == NULL:
                return failing
            mark[p] = 1
            mark[q] = 1
            mark[r] = 1
    return failing


def any_folded(const real[:, ::1] a, const real[:, ::1] b, const int[:, ::1] triangles) -> bool:
    """Whether any triangle's normal in b (n, 3) float64 points against its normal in a (metrics.flipped's
    test, stopping at the first fold): the data generator's per-trial check of a 9,409-vertex caricature."""
    cdef bint found
    with nogil:
        found = _any_folded(a, b, triangles)
    return found


cdef inline void _normal(const real[:, ::1] v, Py_ssize_t i, Py_ssize_t j, Py_ssize_t k,
                         double* nx, double* ny, double* nz) noexcept nogil:
    cdef double ux = <double>v[j, 0] - <double>v[i, 0], uy = <double>v[j, 1] - <double>v[i, 1], uz = <double>v[j, 2] - <double>v[i, 2]
    cdef double wx = <double>v[k, 0] - <double>v[i, 0], wy = <double>v[k, 1] - <double>v[i, 1], wz = <double>v[k, 2] - <double>v[i, 2]
    nx[0] = uy * wz - uz * wy
    ny[0] = uz * wx - ux * wz
    nz[0] = ux * wy - uy * wx


cdef bint _any_folded(const real[:, ::1] a, const real[:, ::1] b,
                      const int[:, ::1] triangles) noexcept nogil:
    cdef Py_ssize_t t, i, j, k
    cdef double ax, ay, az, bx, by, bz
    for t in range(triangles.shape[0]):
        i, j, k = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        _normal(a, i, j, k, &ax, &ay, &az)
        _normal(b, i, j, k, &bx, &by, &bz)
        if ax * bx + ay * by + az * bz < 0.0:
            return True
    return False


def fold_limit(const real[:, ::1] x, const real[:, ::1] y, const int[:, ::1] triangles,
               double start) -> float:
    """smoothing.fold_limit, compiled: the largest s ≥ start for which no triangle unfolded at start
    gets folded (against x) on x + s'(y − x); inf when none does. x, y (n, 3) float64."""
    cdef double out
    with nogil:
        out = _fold_limit(x, y, triangles, start)
    return out


cdef double _fold_limit(const real[:, ::1] x, const real[:, ::1] y, const int[:, ::1] triangles,
                        double start) noexcept nogil:
    cdef Py_ssize_t t, i, j, k
    cdef double e1x, e1y, e1z, e2x, e2y, e2z, f1x, f1y, f1z, f2x, f2y, f2z, nx, ny, nz
    cdef double a, b, c, disc, root, r, best = INFINITY, above
    for t in range(triangles.shape[0]):
        i, j, k = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        e1x, e1y, e1z = <double>x[j, 0] - <double>x[i, 0], <double>x[j, 1] - <double>x[i, 1], <double>x[j, 2] - <double>x[i, 2]
        e2x, e2y, e2z = <double>x[k, 0] - <double>x[i, 0], <double>x[k, 1] - <double>x[i, 1], <double>x[k, 2] - <double>x[i, 2]
        f1x = (<double>y[j, 0] - <double>x[j, 0]) - (<double>y[i, 0] - <double>x[i, 0])
        f1y = (<double>y[j, 1] - <double>x[j, 1]) - (<double>y[i, 1] - <double>x[i, 1])
        f1z = (<double>y[j, 2] - <double>x[j, 2]) - (<double>y[i, 2] - <double>x[i, 2])
        f2x = (<double>y[k, 0] - <double>x[k, 0]) - (<double>y[i, 0] - <double>x[i, 0])
        f2y = (<double>y[k, 1] - <double>x[k, 1]) - (<double>y[i, 1] - <double>x[i, 1])
        f2z = (<double>y[k, 2] - <double>x[k, 2]) - (<double>y[i, 2] - <double>x[i, 2])
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        a = nx * nx + ny * ny + nz * nz
        b = ((e1y * f2z - e1z * f2y) + (f1y * e2z - f1z * e2y)) * nx \
            + ((e1z * f2x - e1x * f2z) + (f1z * e2x - f1x * e2z)) * ny \
            + ((e1x * f2y - e1y * f2x) + (f1x * e2y - f1y * e2x)) * nz
        c = (f1y * f2z - f1z * f2y) * nx + (f1z * f2x - f1x * f2z) * ny + (f1x * f2y - f1y * f2x) * nz
        if not (a > 0.0 and a + b * start + c * start * start > 0.0):
            continue  # folded at start, or degenerate: no orientation to keep
        above = INFINITY
        if fabs(c) < 1e-12 * a:
            if b != 0.0:
                r = -a / b
                if r > start:
                    above = r
        else:
            disc = b * b - 4.0 * a * c
            if disc >= 0.0:
                root = sqrt(disc)
                r = (-b - root) / (2.0 * c)
                if r > start and r < above:
                    above = r
                r = (-b + root) / (2.0 * c)
                if r > start and r < above:
                    above = r
        if above < best:
            best = above
    return best


def edge_limit(const real[:, ::1] x, const real[:, ::1] y, const int[:, ::1] edges,
               double ratio) -> float:
    """smoothing.edge_limit, compiled: the largest s ≥ 0 with every edge of x + s (y − x) at most
    ratio × its length on x; inf when no edge changes. x, y (n, 3) float64."""
    cdef double out
    with nogil:
        out = _edge_limit(x, y, edges, ratio)
    return out


cdef double _edge_limit(const real[:, ::1] x, const real[:, ::1] y, const int[:, ::1] edges,
                        double ratio) noexcept nogil:
    cdef Py_ssize_t k, p, q
    cdef double ex, ey, ez, dx, dy, dz, ee, ed, dd, s, best = INFINITY
    for k in range(edges.shape[0]):
        p, q = edges[k, 0], edges[k, 1]
        ex, ey, ez = <double>x[q, 0] - <double>x[p, 0], <double>x[q, 1] - <double>x[p, 1], <double>x[q, 2] - <double>x[p, 2]
        dx, dy, dz = (<double>y[q, 0] - <double>y[p, 0]) - ex, (<double>y[q, 1] - <double>y[p, 1]) - ey, (<double>y[q, 2] - <double>y[p, 2]) - ez
        ee = ex * ex + ey * ey + ez * ez
        ed = ex * dx + ey * dy + ez * dz
        dd = dx * dx + dy * dy + dz * dz
        if not dd > 1e-18 * (ee if ee > 1e-30 else 1e-30):
            continue
        s = (-ed + sqrt(ed * ed + (ratio * ratio - 1.0) * ee * dd)) / dd
        if s < best:
            best = s
    return best
