"""The baselines of paper 6.3, implemented on our meshes for the quality benchmark.

- Per-frame EDFM: every frame's whole shape exaggerated away from the mean face, x' = μ + k(x − μ)
  (expression included, which is why it does not keep identity or expression across a sequence).
- 3D-landmark baseline: only the 3D landmarks are exaggerated (EDFM on the landmark set, the
  paper's CariGeoGAN stand-in; "a learned or EDFM mapping"), then the mesh is deformed onto them by
  Laplacian deformation with a pre-factorized system (as the paper's 10 ms with a precomputed
  sparse Cholesky).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from magicmirror.translation.data import umbrella_laplacian


def edfm(vertices: np.ndarray, mean: np.ndarray, gain: float) -> np.ndarray:
    """(..., n, 3) cm -> (..., n, 3): exaggerating the difference from the mean by `gain`."""
    return (mean + gain * (vertices - mean)).astype(np.float32)


class LandmarkLaplacianBaseline:
    """Exaggerate landmarks with EDFM, then minimise ‖L(x' − x)‖² + w‖C x' − p'‖².

    mean: (n, 3) cm mean face; triangles (f, 3); handles: (m, 3) vertex indices and (m, 3)
    barycentric weights of the landmarks used as handles; gain: EDFM factor; weight: handle weight.
    """

    def __init__(self, mean: np.ndarray, triangles: np.ndarray, handle_index: np.ndarray,
                 handle_weight: np.ndarray, gain: float, weight: float = 10.0):
        n = len(mean)
        rows = np.repeat(np.arange(len(handle_index)), handle_index.shape[1])
        self.c = sp.csr_matrix((handle_weight.ravel(), (rows, handle_index.ravel())),
                               shape=(len(handle_index), n))
        self.lap = umbrella_laplacian(n, triangles)
        self.mean_lm = self.c @ mean.astype(np.float64)
        self.gain, self.weight = gain, weight
        system = (self.lap.T @ self.lap + weight * (self.c.T @ self.c)).tocsc()
        self._solve = spla.factorized(system)

    def __call__(self, vertices: np.ndarray) -> np.ndarray:
        """(n, 3) cm -> (n, 3) cm caricature."""
        x = np.asarray(vertices, np.float64)
        lm = self.c @ x
        target = self.mean_lm + self.gain * (lm - self.mean_lm)
        rhs = self.lap.T @ (self.lap @ x) + self.weight * (self.c.T @ target)
        return np.stack([self._solve(rhs[:, k]) for k in range(3)], 1).astype(np.float32)
