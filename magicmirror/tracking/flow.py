"""E_flow (Eq. 7): texture-to-frame term comparing albedo differences with image differences.

For mesh edges (a, b) between visible vertices, the residual is α·(ρ_b − ρ_a) − (I(u_b) − I(u_a)):
differences, as in the paper, cancel an additive lighting offset; α (one per frame, least squares)
absorbs the unknown contrast between grey albedo ρ in [0, 1] and grey levels. Mesh edges stand in
for the paper's (i, j+1), (i+1, j) texture-grid neighbours because the albedo is per vertex.
The term enters only the weight step, linearized with the image gradient at the projected points.

Units: e in grey levels (0–255) divided by FLOW_SCALE, and the sum normalized to 75 terms, so a
10-grey-level mismatch weighs like a 1 %IOD landmark misfit in E_fea (tracker module docstring).
"""

from __future__ import annotations

import cv2
import numpy as np

from magicmirror.facemodel.blendshapes import BlendshapeModel
from magicmirror.tracking.pose import project, projection_jacobian

FLOW_SCALE = 10.0
TERMS_NORM = 75.0


class FlowTerm:
    """Precomputed edges and vertex bases for E_flow of one blendshape model."""

    def __init__(self, model: BlendshapeModel, max_edges: int = 600, min_cos: float = 0.3):
        tri = model.triangles
        edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        drho = model.albedo[edges[:, 1]] - model.albedo[edges[:, 0]]
        # keep edges where the albedo has texture: flat edges only see shading changes
        order = np.argsort(-np.abs(drho))[:max_edges]
        edges = edges[order]
        self.active = bool(np.abs(drho[order]).max(initial=0.0) > 1e-3)
        self.vertices, inv = np.unique(edges, return_inverse=True)
        self.edges = inv.reshape(-1, 2)
        self.drho = drho[order].astype(np.float64)
        self.base = model.b0[self.vertices].astype(np.float64)                          # (m, 3)
        self.basis = np.ascontiguousarray(model.deltas[:, self.vertices].astype(np.float64)
                                          .transpose(1, 2, 0))                          # (m, 3, k)
        self.normals = _vertex_normals(model.b0.astype(np.float64), tri)[self.vertices]
        self.min_cos = min_cos

    def residuals(self, w, R, t, K, gray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """-> (e (E,) scaled residuals of visible edges, their rows d e / d w (E, k), edge mask)."""
        cam = (self.base + self.basis @ w) @ R.T + t
        uv = project(cam, K)
        h, wd = gray.shape[:2]
        n_cam = self.normals @ R.T
        facing = -(n_cam * cam).sum(1) / np.linalg.norm(cam, axis=1) > self.min_cos
        inside = (uv[:, 0] > 1) & (uv[:, 0] < wd - 2) & (uv[:, 1] > 1) & (uv[:, 1] < h - 2)
        vis = facing & inside
        mask = vis[self.edges[:, 0]] & vis[self.edges[:, 1]]
        if mask.sum() < 10:
            return np.zeros(0), np.zeros((0, len(w))), mask
        offsets = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], np.float32)
        pts = (uv[None].astype(np.float32) + offsets[:, None] - 0.5).reshape(1, -1, 2)
        img = cv2.remap(np.asarray(gray, np.float32), pts[..., 0], pts[..., 1],
                        cv2.INTER_LINEAR).reshape(5, -1)
        grad = np.stack([0.5 * (img[1] - img[2]), 0.5 * (img[3] - img[4])], axis=1)             # (m, 2)
        J = np.matmul(projection_jacobian(cam, K) @ R, self.basis)                       # (m, 2, k)
        gJ = np.einsum("ma,mak->mk", grad, J)
        a, b = self.edges[mask, 0], self.edges[mask, 1]
        dI = img[0, b] - img[0, a]
        drho = self.drho[mask]
        alpha = max(float(drho @ dI) / float(drho @ drho), 0.0)
        norm = np.sqrt(TERMS_NORM / mask.sum()) / FLOW_SCALE
        e = (alpha * drho - dI) * norm
        rows = -(gJ[b] - gJ[a]) * norm
        return e, rows, mask

    def normal_equations(self, w, R, t, K, gray) -> tuple[np.ndarray, np.ndarray]:
        """Linearized E_flow at w as (G (k, k), b (k,)) to add to the weight step's normal equations."""
        e, rows, _ = self.residuals(w, R, t, K, gray)
        if len(e) == 0:
            return np.zeros((len(w), len(w))), np.zeros(len(w))
        return rows.T @ rows, rows.T @ (rows @ w - e)


def _vertex_normals(v: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(n, 3) vertices, (f, 3) counter-clockwise triangles -> (n, 3) unit area-weighted normals."""
    fn = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])
    n = np.zeros_like(v)
    for c in range(3):
        np.add.at(n, tri[:, c], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def albedo_from_frame(model: BlendshapeModel, weights: np.ndarray, R: np.ndarray, t: np.ndarray,
                      K: np.ndarray, gray: np.ndarray) -> np.ndarray:
    """(n,) float32 grey albedo in [0, 1] sampled from a tracked frame: the image grey level at each
    projected vertex (shading included), the mean of those where a vertex faces away or falls
    outside. A stand-in texture for E_flow when the avatar has none."""
    v = model.evaluate(weights.astype(np.float32)).astype(np.float64)
    cam = v @ R.T + t
    uv = project(cam, K)
    n_cam = _vertex_normals(v, model.triangles) @ R.T
    h, w = gray.shape[:2]
    ok = (-(n_cam * cam).sum(1) / np.linalg.norm(cam, axis=1) > 0.2) & (uv[:, 0] >= 0) & \
        (uv[:, 0] < w - 1) & (uv[:, 1] >= 0) & (uv[:, 1] < h - 1)
    pts = (uv - 0.5).astype(np.float32).reshape(1, -1, 2)
    grey = cv2.remap(np.asarray(gray, np.float32), pts[..., 0], pts[..., 1], cv2.INTER_LINEAR)[0] / 255.0
    return np.where(ok, grey, grey[ok].mean() if ok.any() else 0.5).astype(np.float32)
