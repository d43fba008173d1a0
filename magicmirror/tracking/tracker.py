"""Per-frame face tracking (paper section 5.1, Eqs. 6–10): rigid pose and blendshape weights.

E(R, t, w) = E_fea + μ_flow·E_flow + Σ_j λ_j·w_j + Σ_j μ_j·(w_j − p_j)²,  0 ≤ w ≤ 1.

- E_fea: the landmarks' x, y residual (MediaPipe's z is relative and unreliable), in per cent of
  the inter-ocular distance (IOD), with reliability weights c_i scaled so Σ c_i = 75 (the size of
  a classic sparse landmark set): E_fea ≈ 75·(mean residual in %IOD)², independent of image size.
  The face oval (sliding along the silhouette), the lid margins (re-drawn by perception.eyes) and
  the rings around them have their own weights; on a turned head each fades where its surface
  turns edge-on to the camera (pose_weights).
- E_spa: λ_j = ½·μ_spa·spa_scale_j (EYE_SPA_SCALE favours eyeBlink for the lids).
- E_sm: p = w(k−1) + (1 − sm_damping)·(w(k−1) − w(k−2)) is the prediction; the weight is
  motion-adaptive, as the One-Euro filter's cut-off: μ_j = μ_sm / (1 + (v_j / sm_motion_iod)²),
  v_j the non-rigid landmark motion (what the pose change does not explain) over the landmarks
  shape j moves. A still face holds its weights; a moving part releases its own shapes at once.
  sm_motion_iod = 0 and sm_damping = 0 give the paper's Eq. 9.
- E_flow: off by default (μ_flow = 0).

Solver: pose by Gauss-Newton with w fixed, then w by warm-started shooting (coordinate-descent
lasso, magicmirror.tracking.lasso) on the problem linearized at the current w, alternated
`alternations` times and warm-started from the previous frame. With pose_in_weight_step the
weight step eliminates the 6 pose parameters (a Schur complement) and moves the pose with the
weights, because pose and expression are coupled. Why each default is what it is, with the
measurements: docs/tracking.md.

Frames and units: docs/conventions.md. State is passed in and out; a Tracker holds only what is
constant for one blendshape model and one set of settings, so one Tracker serves many sessions.
Run with BLAS limited to one thread (threadpoolctl): the products are small, and BLAS threads
only contend with each other and with other sessions.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from magicmirror.facemodel.blendshapes import BlendshapeModel
from magicmirror.tracking.flow import FlowTerm
from magicmirror.tracking.landmark_sets import interocular, reliability_weights
from magicmirror.tracking.lasso import box_lasso
from magicmirror.tracking.pose import (
    apply_pose_update,
    initial_pose,
    pose_jacobian,
    project,
    refine_pose,
)

FEA_WEIGHT_SUM = 75.0

# L1 weight factors (of μ_spa) that make the lids' closing a blink: the builtin pack's browDown,
# eyeSquint, eyeWide and eyeLookDown move the lids too, and on the liveportrait clips they took
# most of the closing (eyeBlink peaked at 0.2-0.4 for closed eyes); their own evidence (brows,
# lower lids, gaze) still sets them, at three times the cost. The other gaze shapes (eyeLookIn,
# Out, Up), at the same cost: at 1x they sat at >= 0.95 on 5-33 % of the frames of 14 of 27
# fixture videos (bench.any_face), at 3x on none above 5 %, with jawOpen, smile and blink
# correlations unchanged (d3, d12: within 0.01).
EYE_SPA_SCALE = (("eyeBlink_L", 0.2), ("eyeBlink_R", 0.2),
                 *((f"{n}_{s}", 3.0) for n in ("browDown", "eyeSquint", "eyeWide", "eyeLookDown", "eyeLookIn",
                                               "eyeLookOut", "eyeLookUp") for s in "LR"))


@dataclass(frozen=True)
class _FrameSystem:
    """Per-frame linearization: Aw (2L, k), Ap (2L, 6) scaled Jacobians of the landmark pixels
    (x rows, then y rows) in w and in the pose; Awc, Apc the same times the weights c;
    G = Awᵀ C Aw (+ diag μ), Gwp = Awᵀ C Ap, Hinv = (Apᵀ C Ap)⁻¹, and G_reduced, the Schur
    complement G − Gwp·Hinv·Gwpᵀ (the pose minimized out); S (k, k) E_sm's quadratic form."""

    Aw: np.ndarray
    Awc: np.ndarray
    Apc: np.ndarray
    G: np.ndarray
    Gwp: np.ndarray
    Hinv: np.ndarray
    G_reduced: np.ndarray
    S: np.ndarray | None


@dataclass(frozen=True)
class TrackerSettings:
    """Weights of Eq. 10 and solver limits. μ values are in the units the module docstring states."""

    mu_flow: float = 0.0
    mu_spa: float = 10.0
    spa_scale: tuple[tuple[str, float], ...] = EYE_SPA_SCALE
    mu_sm: float = 1000.0
    sm_damping: float = 0.5
    sm_motion_iod: float = 0.1
    alternations: int = 1
    pose_in_weight_step: bool = True
    pose_iterations: int = 1
    later_pose_iterations: int = 0
    acquire_iterations: int = 10
    lasso_sweeps: int = 50
    lasso_tol: float = 1e-4
    oval_weight: float = 0.25
    eyelid_weight: float = 3.0
    eye_halo_weight: float = 0.1
    poor_error_iod: float = 0.05
    reject_error_iod: float = 0.25
    edge_on_cos: float = 0.2


@dataclass(frozen=True)
class TrackerState:
    """One session's tracking state: last pose (None until a face is acquired), the last two
    weight vectors (None where the history is shorter), frames since the face was last seen, and
    the last frame's detected landmarks u1 (L, 2) px."""

    R: np.ndarray | None = None
    t: np.ndarray | None = None
    w1: np.ndarray | None = None
    w2: np.ndarray | None = None
    lost_frames: int = 0
    frames: int = 0
    u1: np.ndarray | None = None


@dataclass(frozen=True)
class FrameResult:
    """One frame's result. R (3, 3), t (3,) cm map the model frame to the camera frame; weights
    (k,) float64 in [0, 1] in the model's name order; error_iod: mean 2-D distance between the fitted
    and detected landmarks over inter-ocular distance; quality 'good' | 'poor' | 'lost';
    landmarks_2d (L, 2) the fitted landmarks in image pixels. Lost frames have them all None."""

    lost: bool
    quality: str
    R: np.ndarray | None = None
    t: np.ndarray | None = None
    weights: np.ndarray | None = None
    error_iod: float | None = None
    landmarks_2d: np.ndarray | None = None


class Tracker:
    """Tracks one person's blendshape model. `track(state, landmarks, gray, K)` per frame."""

    def __init__(self, model: BlendshapeModel, settings: TrackerSettings | None = None):
        self.settings = settings or TrackerSettings()
        self.names = model.names
        self.k = len(model.names)
        self.base = model.landmarks(model.b0.astype(np.float64))                     # (L, 3)
        # (3, L, k): one matrix product rotates the whole landmark basis
        self.basis = np.ascontiguousarray(
            model.landmarks(model.deltas.astype(np.float64)).transpose(2, 1, 0))
        c = reliability_weights(len(self.base), self.settings.oval_weight, self.settings.eyelid_weight,
                                self.settings.eye_halo_weight)
        self.c = c * (FEA_WEIGHT_SUM / c.sum())
        self.normals = landmark_normals(model)
        self.basis32 = self.basis.astype(np.float32)
        self.basis_flat = self.basis32.reshape(-1, self.k)                               # (3L, k)
        # (k, L): where each shape moves the landmarks (image-plane size of its delta), rows sum to 1
        reach = np.hypot(self.basis[0], self.basis[1]).T
        self.footprint = reach / np.maximum(reach.sum(axis=1, keepdims=True), 1e-12)
        scale = dict(self.settings.spa_scale)
        self.lam = 0.5 * self.settings.mu_spa * np.array([scale.get(n, 1.0) for n in self.names])
        flow = FlowTerm(model) if self.settings.mu_flow > 0 else None
        self.flow = flow if flow is not None and flow.active else None  # flat albedo: no E_flow

    def new_state(self) -> TrackerState:
        return TrackerState()

    def named(self, weights: np.ndarray) -> dict[str, float]:
        """(k,) weights -> {ARKit name: weight}."""
        return {n: float(v) for n, v in zip(self.names, weights, strict=True)}

    def landmark_points(self, w: np.ndarray) -> np.ndarray:
        """(k,) weights -> (L, 3) model-frame landmark positions, cm."""
        return self.base + (self.basis_flat @ w.astype(np.float32)).reshape(3, -1).T

    def track(self, state: TrackerState, landmarks: np.ndarray | None, gray: np.ndarray | None,
              K: np.ndarray) -> tuple[FrameResult, TrackerState]:
        """landmarks (L, 3) image px (MediaPipe convention) or None when no face was found;
        gray (h, w) uint8/float frame for E_flow (may be None); K (3, 3) -> (result, new state)."""
        if landmarks is None:
            return self._lost(state)
        u = np.asarray(landmarks, np.float64)[:, :2]
        iod = float(interocular(u))
        if not np.isfinite(u).all() or iod < 1.0:
            return self._lost(state)
        s = self.settings
        if state.R is None:
            w = np.zeros(self.k)
            R, t = initial_pose(self.base, u, K)
            R, t = refine_pose(self.base, u, self.c, K, R, t, s.acquire_iterations)
            prior = None
        else:
            w, R, t = state.w1, state.R, state.t
            prior = state.w1
            if state.w2 is not None:
                prior = state.w1 + (1.0 - s.sm_damping) * (state.w1 - state.w2)
        scale = 100.0 / iod
        c = self.pose_weights(R, t)
        R0, t0 = R, t
        X = self.landmark_points(w)
        R, t = refine_pose(X, u, c, K, R, t, s.pose_iterations)
        mu = None
        if prior is not None and s.mu_sm > 0:
            mu = np.full(self.k, s.mu_sm)
            if s.sm_motion_iod > 0 and state.u1 is not None:
                mu = mu / (1.0 + (self._shape_motion(X, R0, t0, R, t, u, state.u1, K, scale)
                                  / s.sm_motion_iod) ** 2)
        system = self._frame_system(X, R, t, K, scale, mu, c)
        for i in range(s.alternations):
            if i and s.later_pose_iterations:
                R, t = refine_pose(X, u, c, K, R, t, s.later_pose_iterations)
            w, R, t = self._solve_weights(w, X, R, t, u, K, scale, prior, gray, system)
            X = self.landmark_points(w)
        fitted = project(X @ R.T + t, K)
        err = float(np.linalg.norm(fitted - u, axis=1).mean() / iod)
        if not np.isfinite(err) or err > s.reject_error_iod:
            return self._lost(state)
        quality = "good" if err <= s.poor_error_iod else "poor"
        result = FrameResult(False, quality, R, t, w, err, fitted)
        new = TrackerState(R, t, w, state.w1 if state.R is not None else None, 0, state.frames + 1, u)
        return result, new

    def _shape_motion(self, X, R0, t0, R, t, u, u1, K, scale) -> np.ndarray:
        """(k,) non-rigid landmark motion since the last frame in %IOD, averaged over each shape's
        footprint: the detected motion u − u1 less what the pose change (R0, t0) -> (R, t) moves
        the last fitted face (X (L, 3) its landmark_points)."""
        rigid = project(X @ R.T + t, K) - project(X @ R0.T + t0, K)
        return self.footprint @ (np.linalg.norm(u - u1 - rigid, axis=1) * scale)

    def pose_weights(self, R: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(L,) E_fea weights at pose R (3, 3), t (3,) cm: c, fading linearly to 0 where the neutral
        surface at a landmark turns from facing the camera at a cosine of edge_on_cos (78°) to
        edge-on and beyond (the cosine between its normal and the line of sight). On a turned head
        that is the far side, which the detector can only guess: at full weight it pulled that
        side's shapes to their limit (wojtek at ~45° of yaw: mouthStretchLeft at ≥ 0.95 on 7.8 % of
        the frames, 5.0 % faded). A frontal face fades ~40 of the 468, most at the oval. 0 turns it off."""
        if self.settings.edge_on_cos <= 0:
            return self.c
        cam = self.base @ R.T + t
        facing = -np.einsum("ld,ld->l", self.normals @ R.T, cam) / np.linalg.norm(cam, axis=1)
        return self.c * np.clip(facing / self.settings.edge_on_cos, 0.0, 1.0)

    def _frame_system(self, X, R, t, K, scale, mu, c) -> _FrameSystem:
        """Jacobians and Gram blocks at (w, R, t) (X (L, 3) landmark_points(w)), built once per
        frame: later alternations move the pose and weights little, so they only refresh the residual."""
        L = len(self.base)
        q = X @ R.T
        cam = q + t
        # float32: the Gram matrix is the frame's largest product, and its precision is ample here
        rb = (R.astype(np.float32) @ self.basis32.reshape(3, -1)).reshape(3, L, self.k)
        iz = (scale / cam[:, 2:3]).astype(np.float32)
        px = (cam[:, 0:1] / cam[:, 2:3] * K[0, 0]).astype(np.float32)   # offsets from the principal point
        py = (cam[:, 1:2] / cam[:, 2:3] * K[1, 1]).astype(np.float32)
        Aw = np.empty((2 * L, self.k), np.float32)                                        # (2L, k)
        np.multiply(rb[0], np.float32(K[0, 0]), out=Aw[:L])
        Aw[:L] -= px * rb[2]
        np.multiply(rb[1], np.float32(K[1, 1]), out=Aw[L:])
        Aw[L:] -= py * rb[2]
        Aw *= np.tile(iz, (2, 1))
        Ap = pose_jacobian(q, cam, K) * scale                                             # (2L, 6)
        c2 = np.tile(c, 2)
        Awc = Aw * c2.astype(np.float32)[:, None]
        Apc = Ap * c2[:, None]
        G = (Awc.T @ Aw).astype(np.float64)
        S = None
        if mu is not None:
            S = np.diag(mu)
            G = G + S
        Gwp = (Awc.T @ Ap.astype(np.float32)).astype(np.float64)
        Hinv = np.linalg.inv(Apc.T @ Ap)
        return _FrameSystem(Aw, Awc, Apc, G, Gwp, Hinv, G - Gwp @ Hinv @ Gwp.T, S)

    def _solve_weights(self, w, X, R, t, u, K, scale, prior, gray, fs: _FrameSystem):
        """One linearized lasso step for w (X (L, 3) landmark_points(w)) (Eqs. 6, 8, 9 and
        optionally 7) -> (w, R, t).

        With pose_in_weight_step the pose is minimized out of the linearized problem (its Schur
        complement), so the lasso sees only what the pose cannot explain, and the pose moves with
        the weights; without it the pose is held fixed, as the paper writes."""
        s = self.settings
        cam = X @ R.T + t
        r = (project(cam, K) - u).T.reshape(-1) * scale                               # (2L,)
        y = fs.Aw @ w.astype(np.float32) - r
        b = (fs.Awc.T @ y).astype(np.float64)
        if s.pose_in_weight_step:
            bp = fs.Apc.T @ y.astype(np.float64)
            G, b = fs.G_reduced, b - fs.Gwp @ (fs.Hinv @ bp)
        else:
            G = fs.G
        if self.flow is not None and gray is not None:
            Gf, bf = self.flow.normal_equations(w, R, t, K, gray)
            G = G + s.mu_flow * Gf
            b = b + s.mu_flow * bf
        if prior is not None and fs.S is not None:
            b = b + fs.S @ prior
        w_new, _ = box_lasso(G, b, self.lam, w, max_sweeps=s.lasso_sweeps, tol=s.lasso_tol)
        if s.pose_in_weight_step:
            # residual e = Aw w' + Ap δ − y  ->  δ = Hinv (Apᵀ C y − Gpw w')
            R, t = apply_pose_update(R, t, fs.Hinv @ (bp - fs.Gwp.T @ w_new))
        return w_new, R, t

    def _lost(self, state: TrackerState) -> tuple[FrameResult, TrackerState]:
        return FrameResult(True, "lost"), replace(TrackerState(), lost_frames=state.lost_frames + 1,
                                                  frames=state.frames + 1)


def landmark_normals(model: BlendshapeModel) -> np.ndarray:
    """(L, 3) float64 unit outward normals of the neutral surface b0 at the model's landmarks, model frame."""
    from magicmirror.reconstruction.mesh_ops import vertex_normals

    corners = vertex_normals(model.b0.astype(np.float64), model.triangles)[model.triangles[model.landmark_triangles]]
    n = np.einsum("lcd,lc->ld", corners, model.landmark_barycentric)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)

