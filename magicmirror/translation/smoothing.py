"""Latent temporal smoothing (paper Eq. 22) and the exaggeration-strength control."""

from __future__ import annotations

import numpy as np

from magicmirror.errors import InputError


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


# Above 1, the strength goes this share of the way to the first new fold.
FOLD_MARGIN = 0.95


def apply_strength(regular: np.ndarray, caricature: np.ndarray, strength: float,
                   triangles: np.ndarray | None = None) -> np.ndarray:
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
    it: 15% of the triangles folded at s = 1.5, 28% at s = 2."""
    if not 0.0 <= strength <= 2.0:
        raise InputError(f"strength {strength}: must be in [0, 2]")
    if triangles is not None and strength > 1.0:
        limit = fold_limit(regular, caricature, triangles, start=1.0)
        strength = min(strength, 1.0 + FOLD_MARGIN * (limit - 1.0))
    return (regular + strength * (caricature - regular)).astype(np.float32)


def fold_limit(regular: np.ndarray, caricature: np.ndarray, triangles: np.ndarray, start: float = 0.0) -> float:
    """The largest s ≥ start for which no triangle that is unfolded at `start` gets folded (against
    x) on x + s'·(y − x), s' in [start, s].

    regular x, caricature y: (n, 3) cm; triangles (f, 3). A triangle's normal along the path is
    quadratic in s, so its dot product with x's normal is q(s) = a + b·s + c·s² with a = |n_x|² > 0;
    the limit is the smallest root above start over the triangles with q(start) > 0 (inf when
    there is none). Triangles already folded at start are left out: they stay what they are."""
    x = np.asarray(regular, np.float64)[triangles]
    d = np.asarray(caricature, np.float64)[triangles] - x
    e1, e2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
    f1, f2 = d[:, 1] - d[:, 0], d[:, 2] - d[:, 0]
    n0 = np.cross(e1, e2)
    a = (n0 * n0).sum(-1)
    b = ((np.cross(e1, f2) + np.cross(f1, e2)) * n0).sum(-1)
    c = (np.cross(f1, f2) * n0).sum(-1)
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
