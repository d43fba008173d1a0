"""Mesh graph and pooling hierarchy for the mesh VAEs, as padded gather tables.

Every operator (Chebyshev-scaled Laplacian, down-sampling, up-sampling) is stored as an index table
(rows, width) int64 plus a weight table (rows, width) float32, so that y[r] = Σ_w weight[r, w] ·
x[index[r, w]]. Gather + multiply + sum exports to ONNX and runs fast for any topology, where
sparse tensors do not export.

Pooling: farthest-point sampling picks ⌈n / factor⌉ centres on the level's vertex positions, each
vertex joins its nearest centre (a cluster); down-sampling averages a cluster, up-sampling
interpolates the three nearest coarse vertices with inverse-distance weights, and two coarse
vertices are adjacent when an edge joins their clusters. It plays the role of COMA's quadric
decimation without a mesh-simplification dependency and works on any vertex set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Operator:
    """y[r] = Σ_j weight[r, j] · x[index[r, j]]; index (rows, width) int64, weight float32."""

    index: np.ndarray
    weight: np.ndarray

    def apply(self, x: np.ndarray) -> np.ndarray:
        """(..., n_in, c) -> (..., rows, c); a reference used by tests."""
        return np.einsum("...rwc,rw->...rc", x[..., self.index, :], self.weight)

    def matrix(self, n_in: int) -> sp.csr_matrix:
        """The (rows, n_in) sparse matrix of the operator (float64)."""
        rows = np.repeat(np.arange(len(self.index)), self.index.shape[1])
        return sp.csr_matrix((self.weight.reshape(-1).astype(np.float64), (rows, self.index.reshape(-1))),
                             shape=(len(self.index), n_in))


def from_matrix(m: sp.spmatrix) -> Operator:
    """A sparse (rows, n_in) matrix -> the padded Operator (explicit zeros dropped)."""
    m = sp.csr_matrix(m)
    m.eliminate_zeros()
    rows = [m.indices[m.indptr[r]:m.indptr[r + 1]].tolist() for r in range(m.shape[0])]
    weights = [m.data[m.indptr[r]:m.indptr[r + 1]].tolist() for r in range(m.shape[0])]
    return _pad(rows, weights, fill=[r[0] if r else 0 for r in rows])


@dataclass(frozen=True)
class Hierarchy:
    """laplacians[l]: scaled Laplacian at level l (0 = full mesh); down[l]: level l -> l+1;
    up[l]: level l+1 -> l; sizes[l]: vertex count."""

    sizes: tuple[int, ...]
    laplacians: tuple[Operator, ...]
    down: tuple[Operator, ...]
    up: tuple[Operator, ...]

    def proxy_level(self, max_vertices: int) -> int:
        """The first level with at most max_vertices vertices (0 when the full mesh is that small)."""
        return next((lvl for lvl, n in enumerate(self.sizes[:-1]) if n <= max_vertices), len(self.sizes) - 2)

    def from_level(self, level: int) -> Hierarchy:
        """The hierarchy whose level 0 is this one's `level`."""
        return Hierarchy(self.sizes[level:], self.laplacians[level:], self.down[level:], self.up[level:])

    def down_to(self, level: int) -> Operator:
        """Level 0 -> `level` in one operator: the poolings composed (cluster averages of averages)."""
        m = sp.identity(self.sizes[0], format="csr")
        for lvl in range(level):
            m = self.down[lvl].matrix(self.sizes[lvl]) @ m
        return from_matrix(m)

    def up_from(self, level: int) -> Operator:
        """`level` -> level 0 in one operator: the up-samplings composed."""
        m = sp.identity(self.sizes[level], format="csr")
        for lvl in reversed(range(level)):
            m = self.up[lvl].matrix(self.sizes[lvl + 1]) @ m
        return from_matrix(m)


def edges_from_triangles(triangles: np.ndarray) -> np.ndarray:
    """(f, 3) int -> (e, 2) int64 unique undirected edges (i < j)."""
    t = np.asarray(triangles, dtype=np.int64)
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    e = np.sort(e, axis=1)
    return np.unique(e[e[:, 0] != e[:, 1]], axis=0)


def _pad(rows: list[list[int]], weights: list[list[float]], fill: list[int]) -> Operator:
    width = max(1, max(len(r) for r in rows))
    index = np.array([r + [f] * (width - len(r)) for r, f in zip(rows, fill, strict=True)], dtype=np.int64)
    weight = np.array([w + [0.0] * (width - len(w)) for w in weights], dtype=np.float32)
    return Operator(index, weight)


def scaled_laplacian(n: int, edges: np.ndarray) -> Operator:
    """Chebyshev-scaled normalized Laplacian L̃ = 2L/λmax − I with λmax = 2, i.e. −D^-½ A D^-½.

    Isolated vertices get an all-zero row."""
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for i, j in edges:
        nbrs[i].append(int(j))
        nbrs[j].append(int(i))
    deg = np.array([max(len(r), 1) for r in nbrs], dtype=np.float64)
    weights = [[-1.0 / np.sqrt(deg[i] * deg[j]) for j in r] for i, r in enumerate(nbrs)]
    return _pad(nbrs, weights, fill=list(range(n)))


def farthest_point_sampling(points: np.ndarray, m: int, start: int = 0) -> np.ndarray:
    """(n, d) points -> (m,) int64 indices, greedy farthest-point order from `start`."""
    n = len(points)
    m = min(m, n)
    chosen = np.empty(m, dtype=np.int64)
    chosen[0] = start
    dist = np.linalg.norm(points - points[start], axis=1)
    for k in range(1, m):
        chosen[k] = int(np.argmax(dist))
        dist = np.minimum(dist, np.linalg.norm(points - points[chosen[k]], axis=1))
    return chosen


def pool_level(points: np.ndarray, edges: np.ndarray, factor: int = 4
               ) -> tuple[Operator, Operator, np.ndarray, np.ndarray]:
    """One pooling level: (down, up, coarse points (m, 3), coarse edges (e', 2))."""
    n = len(points)
    m = max(1, int(np.ceil(n / factor)))
    centres = farthest_point_sampling(points, m)
    _, cluster = cKDTree(points[centres]).query(points)
    members = [np.flatnonzero(cluster == c).tolist() for c in range(m)]
    down = _pad(members, [[1.0 / len(r)] * len(r) for r in members], fill=[r[0] for r in members])
    coarse = np.stack([points[r].mean(0) for r in members])
    k = min(3, m)
    dist, near = cKDTree(coarse).query(points, k=k)
    near = np.asarray(near).reshape(n, k)
    w = 1.0 / (np.asarray(dist).reshape(n, k) + 1e-6 * max(np.ptp(points), 1e-9))
    w /= w.sum(1, keepdims=True)
    up = Operator(near.astype(np.int64), w.astype(np.float32))
    ce = np.sort(cluster[edges], axis=1)
    coarse_edges = np.unique(ce[ce[:, 0] != ce[:, 1]], axis=0) if len(ce) else ce
    return down, up, coarse, coarse_edges


def build_hierarchy(points: np.ndarray, triangles: np.ndarray, factor: int = 4,
                    min_vertices: int = 12) -> Hierarchy:
    """Pool by `factor` until a level has ≤ min_vertices vertices (468 -> 117 -> 30 -> 8).

    points: (n, 3) float, a representative shape (the mean face), any units."""
    pts = np.asarray(points, dtype=np.float64)
    edges = edges_from_triangles(triangles)
    sizes, laps, downs, ups = [len(pts)], [scaled_laplacian(len(pts), edges)], [], []
    while sizes[-1] > min_vertices:
        down, up, pts, edges = pool_level(pts, edges, factor)
        downs.append(down)
        ups.append(up)
        sizes.append(len(pts))
        laps.append(scaled_laplacian(len(pts), edges))
    return Hierarchy(tuple(sizes), tuple(laps), tuple(downs), tuple(ups))
