"""Latent temporal smoothing (paper Eq. 22) and the exaggeration-strength control."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from magicmirror.errors import InputError
from magicmirror.translation._guard import path_is_clean

# Exaggeration strength s in [0, MAX_STRENGTH]: 0 the regular face, 1 the trained caricature. The
# one definition: the CLI, the REST take and the live control check against it.
MAX_STRENGTH = 2.0


class LatentSmoother:
    """Per-session filter of the translated codes ȳ_k = G(E_X(x_k)).

    Eq. 22 minimises μ‖ȳ_{k−2} − 2ȳ_{k−1} + z‖² + ‖z − ȳ_k‖² over z; setting the gradient to zero
    gives z = (ȳ_k + μ(2ȳ_{k−1} − ȳ_{k−2})) / (1 + μ): the current code pulled towards the
    linear prediction from the two previous raw codes. The first two frames pass unchanged.
    """

    def __init__(self, mu: float = 1e-3):
        if mu < 0:
            raise ValueError("mu must be ≥ 0")
        self.mu = float(mu)
        self._history: list[np.ndarray] = []

    def reset(self) -> None:
        self._history.clear()

    def __call__(self, code: np.ndarray) -> np.ndarray:
        """(d,) float32 raw code of this frame -> (d,) float32 smoothed code."""
        code = np.asarray(code, dtype=np.float32)
        if len(self._history) == 2:
            older, prev = self._history
            out = (code + self.mu * (2 * prev - older)) / (1 + self.mu)
        else:
            out = code
        self._history = [*self._history[-1:], code]
        return out.astype(np.float32)


# Above 1, the strength goes this share of the way to the first new fold (or over-long edge).
FOLD_MARGIN = 0.95
# No edge of a caricature may grow past this many times its length on the regular face.
MAX_EDGE_RATIO = 3.0


def apply_strength(regular: np.ndarray, caricature: np.ndarray, strength: float,
                   triangles: np.ndarray | None = None, edges: np.ndarray | None = None) -> np.ndarray:
    """Exaggeration control beyond the paper: x + s·(y − x), s in [0, 2].

    regular: (n, 3) the input face; caricature: (n, 3) the trained mapping's output (s = 1). The
    offset y − x is the learned caricature deformation of this face (mostly identity exaggeration,
    since L_ang keeps the expression); scaling it keeps the direction the network learned, so
    s = 0 gives the input exactly, s = 1 the trained mapping, and s = 2 doubles the learned
    exaggeration the way EDFM doubles a deviation, without leaving the family of shapes the
    decoder produces along that direction. Interpolating latent codes instead would need a regular
    face's code in Ȳ, which the caricature VAE never saw.

    With the mesh's triangles (f, 3), a strength above 1 stops FOLD_MARGIN of the way from 1 to
    where extrapolating further would fold a triangle the trained mapping (s = 1) has unfolded, so
    s > 1 adds no fold to those of the mapping itself. Measured on a real tracked sequence without
    it: 15% of the triangles folded at s = 1.5, 28% at s = 2. With the mesh's edges (e, 2) too, it
    also stops before any edge grows past MAX_EDGE_RATIO × its length on x (no spikes)."""
    if not 0.0 <= strength <= MAX_STRENGTH:
        raise InputError(f"strength {strength}: must be in [0, {MAX_STRENGTH:g}]")
    if triangles is not None and strength > 1.0:
        limit = fold_limit(regular, caricature, triangles, start=1.0)
        if edges is not None:
            limit = min(limit, max(1.0, edge_limit(regular, caricature, edges, MAX_EDGE_RATIO)))
        strength = min(strength, 1.0 + FOLD_MARGIN * (limit - 1.0))
    return (regular + strength * (caricature - regular)).astype(np.float32)


def edge_limit(regular: np.ndarray, caricature: np.ndarray, edges: np.ndarray, ratio: float) -> float:
    """The largest s ≥ 0 with every edge (e, 2) of x + s (y − x) at most `ratio` (> 1) × its length on
    x (n, 3): per edge |e + s d|² = ratio² |e|², a quadratic with one positive root."""
    x, y = np.asarray(regular, np.float64), np.asarray(caricature, np.float64)
    e = x[edges[:, 1]] - x[edges[:, 0]]
    return _edge_limit(e, (y[edges[:, 1]] - y[edges[:, 0]]) - e, ratio)


def _edge_limit(e: np.ndarray, d: np.ndarray, ratio: float) -> float:
    """edge_limit from the edge vectors on x and their changes, (e, 3) each."""
    ee, ed, dd = (np.einsum("ij,ij->i", u, w) for u, w in ((e, e), (e, d), (d, d)))
    moving = dd > 1e-18 * np.maximum(ee, 1e-30)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (-ed + np.sqrt(ed**2 + (ratio**2 - 1) * ee * dd)) / dd
    return float(np.min(np.where(moving, s, np.inf), initial=np.inf))


def fold_limit(regular: np.ndarray, caricature: np.ndarray, triangles: np.ndarray, start: float = 0.0) -> float:
    """The largest s ≥ start for which no triangle that is unfolded at `start` gets folded (against
    x) on x + s'·(y − x), s' in [start, s].

    regular x, caricature y: (n, 3) cm; triangles (f, 3). A triangle's normal along the path is
    quadratic in s, so its dot product with x's normal is q(s) = a + b·s + c·s² with a = |n_x|² > 0;
    the limit is the smallest root above start over the triangles with q(start) > 0 (inf when
    there is none). Triangles already folded at start are left out: they stay what they are."""
    x = np.asarray(regular, np.float64)[triangles]
    d = np.asarray(caricature, np.float64)[triangles] - x
    return _fold_limit(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], d[:, 1] - d[:, 0], d[:, 2] - d[:, 0], start)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (m, 3) arrays (np.cross's general path costs ~3× on small rows)."""
    return np.stack([u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1], u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
                     u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]], 1)


def _fold_limit(e1: np.ndarray, e2: np.ndarray, f1: np.ndarray, f2: np.ndarray, start: float) -> float:
    """fold_limit from the triangles' edge vectors on x (e1, e2) and their changes (f1, f2), (f, 3)."""
    n0 = _cross(e1, e2)
    a = np.einsum("ij,ij->i", n0, n0)
    b = np.einsum("ij,ij->i", _cross(e1, f2) + _cross(f1, e2), n0)
    c = np.einsum("ij,ij->i", _cross(f1, f2), n0)
    disc = b * b - 4 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        candidates = np.stack([-a / b, (-b - root) / (2 * c), (-b + root) / (2 * c)])
    linear = np.abs(c) < 1e-12 * a
    valid = np.stack([linear & (b != 0), ~linear & (disc >= 0), ~linear & (disc >= 0)])
    above = np.where(valid & (candidates > start), candidates, np.inf).min(0)
    unfolded = (a + b * start + c * start * start > 0) & (a > 0)  # degenerate inputs have no orientation
    limits = np.where(unfolded, above, np.inf)
    return float(limits.min()) if len(limits) else float("inf")


class MeshGuard:
    """Clean-path tests for one mesh: is_clean compiled (one pass over edges and triangles, no
    temporaries: the per-frame test of a styled caricature), fold_limit and edge_limit through
    difference operators built once (sparse (f, n) and (e, n) matrices; only frames that are not
    clean solve for the limits).

    clean_strength(x, y, s): s when x + s'(y − x) neither folds a triangle of x nor grows an edge
    past MAX_EDGE_RATIO × its length for any s' ≤ s, else FOLD_MARGIN of the way to the first.
    The common case (clean) is decided without solving for the limits: an edge's squared length is
    convex in s', so it is longest at an end; a triangle's q(s') (fold_limit) is positive on [0, s]
    when it is at s and, for a convex q, at its vertex."""

    def __init__(self, triangles: np.ndarray, edges: np.ndarray, n_vertices: int):
        def difference(a: np.ndarray, b: np.ndarray) -> sp.csr_matrix:
            rows = np.arange(len(a))
            return sp.csr_matrix((np.r_[np.ones(len(a)), -np.ones(len(a))], (np.r_[rows, rows], np.r_[b, a])),
                                 shape=(len(a), n_vertices))
        t = np.asarray(triangles)
        self._triangles = np.ascontiguousarray(t, np.int64)
        self._edges = np.ascontiguousarray(edges, np.int64)
        self._e1, self._e2 = difference(t[:, 0], t[:, 1]), difference(t[:, 0], t[:, 2])
        self._edge = difference(edges[:, 0], edges[:, 1])

    def is_clean(self, regular: np.ndarray, caricature: np.ndarray, strength: float) -> bool:
        """Whether x + s'(y − x) is clean for every s' in [0, strength] (no root solving)."""
        return bool(path_is_clean(np.ascontiguousarray(regular, np.float64),
                                   np.ascontiguousarray(caricature, np.float64), float(strength),
                                   self._triangles, self._edges, MAX_EDGE_RATIO**2))

    def fold_limit(self, regular: np.ndarray, caricature: np.ndarray) -> float:
        x, d = np.asarray(regular, np.float64), np.asarray(caricature, np.float64) - regular
        return _fold_limit(self._e1 @ x, self._e2 @ x, self._e1 @ d, self._e2 @ d, 0.0)

    def edge_limit(self, regular: np.ndarray, caricature: np.ndarray) -> float:
        x, d = np.asarray(regular, np.float64), np.asarray(caricature, np.float64) - regular
        return _edge_limit(self._edge @ x, self._edge @ d, MAX_EDGE_RATIO)

    def clean_strength(self, regular: np.ndarray, caricature: np.ndarray, strength: float) -> float:
        if self.is_clean(regular, caricature, strength):
            return float(strength)
        limit = min(self.fold_limit(regular, caricature), self.edge_limit(regular, caricature))
        return float(strength if limit >= strength else FOLD_MARGIN * limit)
