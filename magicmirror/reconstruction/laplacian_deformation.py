"""Laplacian deformation of the coarse mesh onto the bundle-adjusted points (paper 4.1, after Eq. 3).

The displacement d = x − v⁰ minimizes ‖L d‖² + Σ_c w_c ‖C_c x − p_c‖²: L is the cotangent Laplacian of the
coarse mesh, so its differential coordinates (its detail) are kept while each constrained point
(a vertex, or a barycentric point such as a landmark) moves onto its target.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from magicmirror.reconstruction.mesh_ops import cotangent_laplacian


def deform_to_points(vertices: np.ndarray, triangles: np.ndarray, constraints: sp.spmatrix,
                     targets: np.ndarray, weights: np.ndarray, stiffness: float = 1.0) -> np.ndarray:
    """(n, 3) cm, (f, 3), (c, n) sparse rows (C @ x = constrained points), (c, 3) cm, (c,) ≥ 0 -> (n, 3).

    stiffness scales the constraint weights against the Laplacian term (larger: closer to the
    targets, less smoothing of their noise)."""
    v0 = np.asarray(vertices, np.float64)
    L = cotangent_laplacian(v0, triangles)
    LtL = (L.T @ L).tocsr()
    scale = stiffness * float(LtL.diagonal().mean())
    C = sp.csr_matrix(constraints)
    W = sp.diags(scale * np.asarray(weights, np.float64))
    # A tiny ridge keeps vertices outside every constraint's reach (and the LtL null space) in place.
    A = (LtL + C.T @ W @ C + 1e-8 * scale * sp.identity(len(v0))).tocsc()
    rhs = C.T @ (W @ (np.asarray(targets, np.float64) - C @ v0))
    return v0 + spla.splu(A).solve(np.asarray(rhs))
