"""Mesh operators shared by the reconstruction steps: normals, triangle frames, Laplacian.

All arrays are in the model frame (docs/conventions.md), centimetres, unless a docstring says otherwise.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def face_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n, 3) vertices, (f, 3) int triangles -> (f, 3) area-weighted normals (length = 2·area)."""
    v = vertices[triangles]
    return np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n, 3) vertices -> (n, 3) unit normals, area-weighted mean of the incident faces' normals."""
    fn = face_normals(vertices, triangles)
    vn = np.zeros_like(vertices, dtype=np.float64)
    for c in range(3):
        np.add.at(vn, triangles[:, c], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.maximum(norm, 1e-12)


def triangle_frames(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n, 3), (f, 3) -> (f, 3, 3) frames [e1 e2 n/sqrt|n|] as columns (Sumner & Popović 2004, Eq. 3).

    e1 = v1 − v0, e2 = v2 − v0; the scaled normal stands in for the fourth vertex.
    """
    v = vertices[triangles].astype(np.float64)
    e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    n = np.cross(e1, e2)
    e3 = n / np.sqrt(np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300))
    return np.stack([e1, e2, e3], axis=2)


def cotangent_laplacian(vertices: np.ndarray, triangles: np.ndarray) -> sp.csr_matrix:
    """(n, n) sparse Laplacian L = D − W with clamped cotangent weights (positive semi-definite).

    Negative cotangents (obtuse angles) are clamped to a small positive value so the operator stays
    an M-matrix on irregular meshes such as the 468-point MediaPipe tessellation.
    """
    n = len(vertices)
    v = vertices[triangles].astype(np.float64)
    rows, cols, weights = [], [], []
    for k in range(3):
        i, j, o = (k + 1) % 3, (k + 2) % 3, k  # edge (i, j) opposite corner o
        a = v[:, i] - v[:, o]
        b = v[:, j] - v[:, o]
        cot = np.einsum("fd,fd->f", a, b) / np.maximum(np.linalg.norm(np.cross(a, b), axis=1), 1e-12)
        w = 0.5 * np.clip(cot, 1e-3, 1e3)
        rows += [triangles[:, i], triangles[:, j]]
        cols += [triangles[:, j], triangles[:, i]]
        weights += [w, w]
    W = sp.coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    return (sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W).tocsr()


def barycentric_matrix(triangles: np.ndarray, point_triangles: np.ndarray, barycentric: np.ndarray,
                       n_vertices: int) -> sp.csr_matrix:
    """(m, n) sparse matrix B with B @ vertices = points given by barycentric weights on triangles."""
    m = len(point_triangles)
    rows = np.repeat(np.arange(m), 3)
    cols = triangles[point_triangles].ravel()
    return sp.csr_matrix((np.asarray(barycentric, np.float64).ravel(), (rows, cols)), shape=(m, n_vertices))
