"""Latent temporal smoothing (paper Eq. 22) and the exaggeration-strength control."""

from __future__ import annotations

import numpy as np

from magicmirror.errors import InputError
from magicmirror.translation import _guard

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
    x (n, 3): per edge |e + s d|² = ratio² |e|², a quadratic with one positive root (compiled:
    _guard.edge_limit)."""
    return _guard.edge_limit(*_coordinates(regular, caricature), _indices(edges), float(ratio))


def fold_limit(regular: np.ndarray, caricature: np.ndarray, triangles: np.ndarray, start: float = 0.0) -> float:
    """The largest s ≥ start for which no triangle that is unfolded at `start` gets folded (against
    x) on x + s'·(y − x), s' in [start, s].

    regular x, caricature y: (n, 3) cm; triangles (f, 3). A triangle's normal along the path is
    quadratic in s, so its dot product with x's normal is q(s) = a + b·s + c·s² with a = |n_x|² > 0;
    the limit is the smallest root above start over the triangles with q(start) > 0 (inf when
    there is none). Triangles already folded at start are left out: they stay what they are.
    Compiled (_guard.fold_limit): 0.67 against 4.7 ms in numpy on the ICT mesh's 18,460 triangles,
    where a styled frame that is not clean solves it up to ten times."""
    return _guard.fold_limit(*_coordinates(regular, caricature), _indices(triangles), float(start))


def _coordinates(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two (n, 3) arrays for the compiled loops: contiguous, both float32 when both are, else float64."""
    dtype = np.float32 if np.asarray(a).dtype == np.float32 and np.asarray(b).dtype == np.float32 else np.float64
    return np.ascontiguousarray(a, dtype), np.ascontiguousarray(b, dtype)


def _indices(v: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(v, np.int32)


class MeshGuard:
    """Clean-path tests for one mesh, compiled (_guard): is_clean (one pass over edges and
    triangles, no temporaries: the per-frame test of a styled caricature), and fold_limit and
    edge_limit, which only frames that are not clean solve.

    clean_strength(x, y, s): s when x + s'(y − x) neither folds a triangle of x nor grows an edge
    past MAX_EDGE_RATIO × its length for any s' ≤ s, else FOLD_MARGIN of the way to the first.
    The common case (clean) is decided without solving for the limits: an edge's squared length is
    convex in s', so it is longest at an end; a triangle's q(s') (fold_limit) is positive on [0, s]
    when it is at s and, for a convex q, at its vertex."""

    def __init__(self, triangles: np.ndarray, edges: np.ndarray, n_vertices: int):
        self._triangles, self._edges = _indices(triangles), _indices(edges)
        # the compiled loops do not check bounds
        if max(int(self._triangles.max(initial=0)), int(self._edges.max(initial=0))) >= n_vertices:
            raise ValueError(f"triangles or edges index past the mesh's {n_vertices} vertices")

    def is_clean(self, regular: np.ndarray, caricature: np.ndarray, strength: float) -> bool:
        """Whether x + s'(y − x) is clean for every s' in [0, strength] (no root solving)."""
        return bool(_guard.path_is_clean(*_coordinates(regular, caricature), float(strength),
                                         self._triangles, self._edges, MAX_EDGE_RATIO**2))

    def fold_limit(self, regular: np.ndarray, caricature: np.ndarray) -> float:
        return _guard.fold_limit(*_coordinates(regular, caricature), self._triangles, 0.0)

    def edge_limit(self, regular: np.ndarray, caricature: np.ndarray) -> float:
        return _guard.edge_limit(*_coordinates(regular, caricature), self._edges, MAX_EDGE_RATIO)

    def clean_strength(self, regular: np.ndarray, caricature: np.ndarray, strength: float) -> float:
        if self.is_clean(regular, caricature, strength):
            return float(strength)
        return self.kept_strength(regular, caricature, strength)

    def kept_strength(self, regular: np.ndarray, caricature: np.ndarray, strength: float) -> float:
        """clean_strength for a path already found not clean at `strength`: the limits solved."""
        limit = min(self.fold_limit(regular, caricature), self.edge_limit(regular, caricature))
        return float(strength if limit >= strength else FOLD_MARGIN * limit)


def failing_vertices(regular: np.ndarray, caricature: np.ndarray, strength: float, triangles: np.ndarray,
                     edges: np.ndarray) -> np.ndarray:
    """(n,) bool: the vertices of the edges and triangles that make x + s'(y − x), s' in [0, strength],
    not clean (MeshGuard.is_clean's rules: an edge past MAX_EDGE_RATIO × its length on x, or a
    triangle of x with an orientation that folds). x, y (n, 3) cm. Compiled (_guard.mark_failing):
    where a path fails, not just whether."""
    x, y = _coordinates(regular, caricature)
    mark = np.zeros(len(x), np.uint8)
    _guard.mark_failing(x, y, float(strength), _indices(triangles), _indices(edges), MAX_EDGE_RATIO**2, mark)
    return mark.astype(bool)
