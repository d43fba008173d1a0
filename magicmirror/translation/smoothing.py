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


def apply_strength(regular: np.ndarray, caricature: np.ndarray, strength: float) -> np.ndarray:
    """Exaggeration control beyond the paper: x + s·(y − x), s in [0, 2].

    regular: (n, 3) the input face; caricature: (n, 3) the trained mapping's output (s = 1). The
    offset y − x is the learned caricature deformation of this face (mostly identity exaggeration,
    since L_ang keeps the expression); scaling it keeps the direction the network learned, so
    s = 0 gives the input exactly, s = 1 the trained mapping, and s = 2 doubles the learned
    exaggeration the way EDFM doubles a deviation, without leaving the family of shapes the
    decoder produces along that direction. Interpolating latent codes instead would need a regular
    face's code in Ȳ, which the caricature VAE never saw."""
    if not 0.0 <= strength <= 2.0:
        raise InputError(f"strength {strength}: must be in [0, 2]")
    return (regular + strength * (caricature - regular)).astype(np.float32)
