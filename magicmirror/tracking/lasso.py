"""Box-constrained lasso by warm-started coordinate descent (the "shooting" method, Fu 1998).

minimise ½·wᵀGw − bᵀw + Σ lam_i·w_i  subject to lo ≤ w ≤ hi with lo ≥ 0 (so |w_i| = w_i).
G (k, k) symmetric positive definite. Correlated blendshapes make coordinate descent take tens of
sweeps, each a sequential loop over k coordinates; numba compiles the loop (about 20 ns a
coordinate against microseconds in the interpreter), which is what keeps the fit under 1.5 ms.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _shooting(G, b, lam, w, lo, hi, max_sweeps, tol):  # pragma: no cover - compiled
    k = w.shape[0]
    grad = G @ w - b
    sweeps = 0
    while sweeps < max_sweeps:
        sweeps += 1
        moved = 0.0
        for j in range(k):
            old = w[j]
            new = old - (grad[j] + lam[j]) / G[j, j]
            new = min(max(new, lo), hi)
            d = new - old
            if d != 0.0:
                w[j] = new
                for i in range(k):
                    grad[i] += d * G[j, i]
                moved = max(moved, abs(d))
        if moved < tol:
            break
    return sweeps


def box_lasso(G: np.ndarray, b: np.ndarray, lam: float | np.ndarray, w0: np.ndarray, lo: float = 0.0,
              hi: float = 1.0, max_sweeps: int = 50, tol: float = 1e-4) -> tuple[np.ndarray, int]:
    """G (k, k), b (k,), lam scalar or (k,) per coordinate, w0 (k,) warm start -> (w (k,) float64, sweeps).

    Stops when no coordinate moved more than tol in a sweep, or after max_sweeps."""
    w = np.clip(np.asarray(w0, np.float64), lo, hi)
    sweeps = _shooting(np.ascontiguousarray(G, np.float64), np.asarray(b, np.float64),
                       np.broadcast_to(np.asarray(lam, np.float64), w.shape).copy(),
                       w, float(lo), float(hi), int(max_sweeps), float(tol))
    return w, int(sweeps)
