"""Named parts of the 468-vertex MediaPipe topology (lips, lids, brows, ...) as ordered index arrays.

Built from the published contour edge sets plus a reference shape (model frame) that tells upper
from lower and the subject's left (+X) from right. Indices are MediaPipe landmark numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from magicmirror.facemodel.topology import Connections

# Single-point landmarks used as anchors (MediaPipe numbering; _L/_R are the subject's sides).
MOUTH_CORNER_L, MOUTH_CORNER_R = 291, 61
INNER_CORNER_L, INNER_CORNER_R = 308, 78
EYE_OUTER_L, EYE_INNER_L, EYE_OUTER_R, EYE_INNER_R = 263, 362, 33, 133
NOSE_TIP, CHIN, FOREHEAD_TOP, GLABELLA = 1, 152, 10, 168
UPPER_LIP_TOP, LOWER_LIP_BOTTOM, STOMION_UP, STOMION_DOWN = 0, 17, 13, 14
ALA_L, ALA_R = 327, 98
CHEEK_L, CHEEK_R = 425, 205
CHEEKBONE_L, CHEEKBONE_R = 330, 101
JAW_ANGLE_L, JAW_ANGLE_R = 397, 172
TEMPLE_L, TEMPLE_R = 454, 234


@dataclass(frozen=True)
class Side:
    """One side's eye and brow: lids ordered from inner to outer corner (corners excluded)."""

    eye_outer: int
    eye_inner: int
    upper_lid: np.ndarray
    lower_lid: np.ndarray
    brow: np.ndarray  # ordered inner -> outer


@dataclass(frozen=True)
class Anatomy:
    left: Side
    right: Side
    upper_lip_outer: np.ndarray  # ordered by x, corners excluded
    lower_lip_outer: np.ndarray
    upper_lip_inner: np.ndarray
    lower_lip_inner: np.ndarray
    nose: np.ndarray
    oval: np.ndarray
    midline: np.ndarray

    def side(self, s: int) -> Side:
        return self.left if s > 0 else self.right

    @property
    def upper_lip(self) -> np.ndarray:
        return np.concatenate([self.upper_lip_outer, self.upper_lip_inner])

    @property
    def lower_lip(self) -> np.ndarray:
        return np.concatenate([self.lower_lip_outer, self.lower_lip_inner])

    @property
    def lips(self) -> np.ndarray:
        return np.concatenate([self.upper_lip, self.lower_lip,
                               [MOUTH_CORNER_L, MOUTH_CORNER_R, INNER_CORNER_L, INNER_CORNER_R]])


def _paths_between(edges: np.ndarray, a: int, b: int) -> list[list[int]]:
    """The two simple paths from a to b around a closed contour loop given as edges."""
    adj: dict[int, list[int]] = {}
    for u, v in edges:
        adj.setdefault(int(u), []).append(int(v))
        adj.setdefault(int(v), []).append(int(u))
    paths = []
    for start in adj[a]:
        path, prev, cur = [], a, start
        while cur != b:
            path.append(cur)
            prev, cur = cur, next(x for x in adj[cur] if x != prev)
        paths.append(path)
    return paths


def _upper_lower(edges: np.ndarray, a: int, b: int, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p, q = _paths_between(edges, a, b)
    if ref[p, 1].mean() < ref[q, 1].mean():
        p, q = q, p
    return np.asarray(p), np.asarray(q)


def _loops(edges: np.ndarray) -> list[np.ndarray]:
    """Split an edge set into its connected components, each an (e, 2) edge array."""
    n = int(edges.max()) + 1
    graph = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    return [edges[label[edges[:, 0]] == c] for c in np.unique(label[edges[:, 0]])]


def _component_with(edges: np.ndarray, vertex: int) -> np.ndarray:
    return next(loop for loop in _loops(edges) if vertex in loop)


def _by_abs_x(idx: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return idx[np.argsort(np.abs(ref[idx, 0]))]


def build_anatomy(conn: Connections, ref: np.ndarray, sigma: np.ndarray) -> Anatomy:
    """ref: (468, 3) reference shape, model frame (+X subject's left, +Y up); sigma: mirror pairing."""
    lips = conn.edges["FACEMESH_LIPS"]
    outer = _component_with(lips, MOUTH_CORNER_L)
    inner = _component_with(lips, INNER_CORNER_L)
    uo, lo = _upper_lower(outer, MOUTH_CORNER_R, MOUTH_CORNER_L, ref)
    ui, li = _upper_lower(inner, INNER_CORNER_R, INNER_CORNER_L, ref)

    def side(eye_key: str, brow_key: str, outer_c: int, inner_c: int) -> Side:
        up, low = _upper_lower(conn.edges[eye_key], inner_c, outer_c, ref)
        return Side(outer_c, inner_c, up, low, _by_abs_x(conn.vertices(brow_key), ref))

    left = side("FACEMESH_LEFT_EYE", "FACEMESH_LEFT_EYEBROW", EYE_OUTER_L, EYE_INNER_L)
    right = side("FACEMESH_RIGHT_EYE", "FACEMESH_RIGHT_EYEBROW", EYE_OUTER_R, EYE_INNER_R)
    return Anatomy(left=left, right=right, upper_lip_outer=uo, lower_lip_outer=lo,
                   upper_lip_inner=ui, lower_lip_inner=li,
                   nose=conn.vertices("FACEMESH_NOSE"), oval=conn.vertices("FACEMESH_FACE_OVAL"),
                   midline=np.nonzero(sigma == np.arange(len(sigma)))[0])
