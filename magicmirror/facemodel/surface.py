"""Closest points on a triangle surface (no spatial-index dependency): candidates from a k-d tree of
triangle centroids plus the triangles around the nearest vertex, exact point-triangle distance."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree


class Surface:
    """A triangle surface for repeated closest-point queries.

    vertices: (n, 3) float; triangles: (f, 3) int.
    """

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, candidates: int = 24):
        self.v = np.asarray(vertices, dtype=np.float64)
        self.t = np.asarray(triangles)
        self.corners = self.v[self.t]
        self._centroids = cKDTree(self.corners.mean(axis=1))
        self._vertices = cKDTree(self.v)
        mesh = trimesh.Trimesh(self.v, self.t, process=False)
        faces = mesh.vertex_faces  # (n, max_valence), padded with -1
        self._vertex_faces = np.where(faces < 0, faces.max(axis=1, keepdims=True), faces)
        self.k = min(candidates, len(self.t))

    def closest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, 3) points -> closest surface points (q, 3), triangle indices (q,), barycentric (q, 3)."""
        p = np.asarray(points, dtype=np.float64)
        _, near_t = self._centroids.query(p, k=self.k)
        _, near_v = self._vertices.query(p)
        cand = np.concatenate([near_t.reshape(len(p), -1), self._vertex_faces[near_v]], axis=1)
        q = np.repeat(p, cand.shape[1], axis=0)
        cp = trimesh.triangles.closest_point(self.corners[cand.ravel()], q).reshape(len(p), -1, 3)
        d = np.linalg.norm(cp - p[:, None, :], axis=2)
        best = np.argmin(d, axis=1)
        rows = np.arange(len(p))
        tri = cand[rows, best]
        point = cp[rows, best]
        bary = trimesh.triangles.points_to_barycentric(self.corners[tri], point)
        bary = np.clip(bary, 0.0, 1.0)
        bary /= bary.sum(axis=1, keepdims=True)
        return point, tri.astype(np.int32), bary
