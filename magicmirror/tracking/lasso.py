"""Box-constrained lasso by warm-started coordinate descent (the "shooting" method, Fu 1998).

minimise ½·wᵀGw − bᵀw + Σ lam_i·w_i  subject to lo ≤ w ≤ hi with lo ≥ 0 (so |w_i| = w_i).
G (k, k) symmetric positive definite. Correlated blendshapes make coordinate descent take tens of
sweeps, each a sequential loop over k coordinates; the loop is compiled (_shooting.pyx, Cython: about
20 ns a coordinate against microseconds in the interpreter), which is what keeps the fit under 1.5 ms.
"""

from __future__ import annotations

import numpy as np

from magicmirror.tracking._shooting import shooting


def box_lasso(G: np.ndarray, b: np.ndarray, lam: float | np.ndarray, w0: np.ndarray, lo: float = 0.0,
              hi: float = 1.0, max_sweeps: int = 50, tol: float = 1e-4) -> tuple[np.ndarray, int]:
    """G (k, k), b (k,), lam scalar or (k,) per coordinate, w0 (k,) warm start -> (w (k,) float64, sweeps).

    Stops when no coordinate moved more than tol in a sweep, or after max_sweeps."""
    w = np.clip(np.asarray(w0, np.float64), lo, hi)
    G = np.ascontiguousarray(G, np.float64)
    grad = np.ascontiguousarray(G @ w - np.asarray(b, np.float64))
    sweeps = shooting(G, grad, np.broadcast_to(np.asarray(lam, np.float64), w.shape).copy(),
                      w, float(lo), float(hi), int(max_sweeps), float(tol))
    return w, int(sweeps)
