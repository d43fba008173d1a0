"""Deformation transfer (Sumner & Popović 2004): the template's expressions onto a person's b0.

Each source triangle's deformation gradient Q = Ṽ V⁻¹ (frames with the scaled-normal fourth vertex) is
matched by the target's gradients T = X G in least squares, with the target's fourth vertices as extra
unknowns. The normal matrix depends only on the target neutral, so it is factorized once and every
expression (and coordinate) is one more right-hand side. Source and target share the topology.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from magicmirror.reconstruction.mesh_ops import triangle_frames

# E maps [x_a, x_b, x_c, x_d] to the frame edges [x_b − x_a, x_c − x_a, x_d − x_a].
_E = np.array([[-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])

# Relative weight of the pull towards the naive transfer (b0 + source deltas × the targets' size
# ratio). It only fixes the translation of each connected component, which gradients cannot see;
# where the target is the source, or the source scaled, the naive transfer is the exact solution,
# so the pull changes nothing there.
_ANCHOR = 1e-6


@dataclass(frozen=True)
class TransferResult:
    """deltas (k, n, 3) float32 cm: target expression − target neutral, per source expression."""

    deltas: np.ndarray


def deformation_gradients(neutral: np.ndarray, deformed: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n, 3), (..., n, 3), (f, 3) -> (..., f, 3, 3) per-triangle deformation gradients Ṽ V⁻¹."""
    inv = np.linalg.inv(triangle_frames(neutral, triangles))
    if deformed.ndim == 2:
        return triangle_frames(deformed, triangles) @ inv
    return np.stack([triangle_frames(d, triangles) @ inv for d in deformed])


def _fourth_vertices(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n, 3) -> (f, 3) positions v0 + n/sqrt|n| of each triangle's fourth vertex."""
    return vertices[triangles[:, 0]].astype(np.float64) + triangle_frames(vertices, triangles)[:, :, 2]


def _usable(frames: np.ndarray) -> np.ndarray:
    """(f, 3, 3) -> (f,) bool: triangles whose frame is well conditioned (not degenerate)."""
    det = np.abs(np.linalg.det(frames))
    scale = np.median(det[det > 0]) if np.any(det > 0) else 1.0
    return det > 1e-8 * scale


class DeformationTransfer:
    """Factorized transfer onto one target neutral; call transfer() for any source expressions.

    source_neutral, target_neutral: (n, 3) cm, same topology; triangles (f, 3) int.
    """

    def __init__(self, source_neutral: np.ndarray, target_neutral: np.ndarray, triangles: np.ndarray):
        self.triangles = np.asarray(triangles, np.int64)
        self.source = np.asarray(source_neutral, np.float64)
        self.target = np.asarray(target_neutral, np.float64)
        n, f = len(self.target), len(self.triangles)
        src_frames = triangle_frames(self.source, self.triangles)
        tgt_frames = triangle_frames(self.target, self.triangles)
        self.keep = _usable(src_frames) & _usable(tgt_frames)
        self.src_inv = np.linalg.inv(np.where(self.keep[:, None, None], src_frames, np.eye(3)))
        G = _E @ np.linalg.inv(np.where(self.keep[:, None, None], tgt_frames, np.eye(3)))  # (f, 4, 3)
        kept = np.flatnonzero(self.keep)
        cols = np.concatenate([self.triangles[kept], n + kept[:, None]], axis=1)  # (f', 4)
        # Row (t, c) of A holds G[t, :, c] at the 4 unknowns of triangle t.
        rows = np.repeat(np.arange(3 * len(kept)), 4)
        data = G[kept].transpose(0, 2, 1).reshape(-1)
        self.A = sp.csr_matrix((data, (rows, np.repeat(cols, 3, axis=0).reshape(-1))), shape=(3 * len(kept), n + f))
        AtA = (self.A.T @ self.A).tocsr()
        self.anchor = _ANCHOR * float(AtA.diagonal().mean())
        AtA = (AtA + self.anchor * sp.identity(n + f, format="csr")).tocsr()
        # Each fourth vertex appears in its own triangle only, so its block is diagonal: eliminate the
        # fourth vertices exactly (Schur complement) and factorize the n × n vertex system.
        self.dd_inv = 1.0 / AtA[n:, n:].diagonal()
        self.vd = AtA[:n, n:].tocsr()
        schur = AtA[:n, :n] - self.vd @ sp.diags(self.dd_inv) @ AtA[n:, :n]
        self.solver = spla.splu(schur.tocsc())
        self.n, self.kept = n, kept
        self.target4 = _fourth_vertices(self.target, self.triangles)
        self.source4 = _fourth_vertices(self.source, self.triangles)
        spread = [np.sqrt(((x - x.mean(axis=0)) ** 2).sum(axis=1).mean()) for x in (self.target, self.source)]
        self.size_ratio = float(spread[0] / max(spread[1], 1e-12))

    def transfer(self, source_deformed: np.ndarray) -> TransferResult:
        """(k, n, 3) source expressions (absolute positions) -> deltas of the transferred target shapes."""
        src = np.asarray(source_deformed, np.float64)
        k = len(src)
        rhs = np.empty((self.n + len(self.triangles), 3 * k))
        for e in range(k):
            Q = triangle_frames(src[e], self.triangles) @ self.src_inv  # (f, 3, 3)
            q = Q[self.kept].transpose(0, 2, 1).reshape(-1, 3)  # rows (t, c), columns = coordinate r
            naive = np.concatenate([self.target + self.size_ratio * (src[e] - self.source),
                                    self.target4 + self.size_ratio * (_fourth_vertices(src[e], self.triangles)
                                                                      - self.source4)])
            rhs[:, 3 * e:3 * e + 3] = self.A.T @ q + self.anchor * naive
        b = rhs[: self.n] - self.vd @ (self.dd_inv[:, None] * rhs[self.n:])
        # One column at a time: SuperLU's multi-column solve measured 6x slower than this loop here.
        x = np.stack([self.solver.solve(np.ascontiguousarray(b[:, c])) for c in range(b.shape[1])], axis=1)
        deltas = x.reshape(self.n, k, 3).transpose(1, 0, 2) - self.target[None]
        return TransferResult(deltas=deltas.astype(np.float32))


def transfer_expressions(source_neutral: np.ndarray, source_deltas: np.ndarray, target_neutral: np.ndarray,
                         triangles: np.ndarray) -> np.ndarray:
    """(n, 3), (k, n, 3) deltas, (n, 3), (f, 3) -> (k, n, 3) float32 target deltas (cm)."""
    dt = DeformationTransfer(source_neutral, target_neutral, triangles)
    return dt.transfer(np.asarray(source_neutral, np.float64)[None] + source_deltas).deltas
