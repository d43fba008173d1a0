"""Smooth displacement fields on a triangle mesh: biharmonic interpolation of handle displacements.

Used to author region-based shapes: a few handle vertices get a displacement, vertices outside the
support are held still, and everything in between follows the smoothest (biharmonic) field.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def cotangent_laplacian(vertices: np.ndarray, triangles: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Cotangent Laplacian L (n, n), negative semi-definite, and lumped (barycentric) vertex areas (n,).

    vertices: (n, 3) float; triangles: (f, 3) int. Cotangent weights are clipped at 0 so that
    slivers cannot make the operator indefinite.
    """
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles)
    n = len(v)
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, o = t[:, (k + 1) % 3], t[:, (k + 2) % 3], t[:, k]
        a, b = v[i] - v[o], v[j] - v[o]
        cot = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(np.cross(a, b), axis=1), 1e-12)
        w = np.maximum(cot, 0.0) / 2
        rows += [i, j]
        cols += [j, i]
        vals += [w, w]
    w = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    lap = w - sp.diags(np.asarray(w.sum(axis=1)).ravel())
    area = np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1) / 6
    mass = np.bincount(t.ravel(), np.repeat(area, 3), minlength=n)
    return lap.tocsr(), np.maximum(mass, 1e-12)


class Biharmonic:
    """Biharmonic interpolation on one mesh: fill(values, known) -> smooth field on all vertices."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray):
        lap, mass = cotangent_laplacian(vertices, triangles)
        self._q = (lap.T @ sp.diags(1.0 / mass) @ lap).tocsr()
        self.n = len(vertices)

    def fill(self, values: np.ndarray, known: np.ndarray) -> np.ndarray:
        """values: (n, d) with the known rows set; known: (n,) bool. Returns (n, d) float64 where
        known rows equal values and unknown rows minimise the biharmonic energy."""
        values = np.asarray(values, dtype=np.float64).reshape(self.n, -1)
        free = ~np.asarray(known, dtype=bool)
        out = values.copy()
        if not free.any():
            return out
        q_ff = self._q[free][:, free]
        q_fk = self._q[free][:, ~free]
        rhs = -(q_fk @ values[~free])
        out[free] = spla.spsolve(q_ff.tocsc(), rhs).reshape(int(free.sum()), -1)
        return out
