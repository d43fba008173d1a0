"""Synthetic ground truth for the tracker: a blendshape model's landmarks projected at known poses
and sparse weights, plus landmark noise. Used by the tests and bench/tracking.py."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from magicmirror.facemodel.blendshapes import BlendshapeModel


@dataclass(frozen=True)
class SyntheticSequence:
    """landmarks (T, L, 3) px (MediaPipe convention: z on the x scale, relative); R (T, 3, 3);
    t (T, 3) cm; weights (T, k) ground truth; K (3, 3); observable (k,) bool: shapes that move
    the landmarks by at least min_motion_cm and so can be recovered at all."""

    landmarks: np.ndarray
    R: np.ndarray
    t: np.ndarray
    weights: np.ndarray
    K: np.ndarray
    observable: np.ndarray


def observable_shapes(model: BlendshapeModel, min_motion_cm: float = 0.15) -> np.ndarray:
    """(k,) bool: blendshapes whose largest landmark displacement is at least min_motion_cm."""
    lm = model.landmarks(model.deltas.astype(np.float64))                               # (k, L, 3)
    return np.linalg.norm(lm, axis=-1).max(axis=1) >= min_motion_cm


def make_sequence(model: BlendshapeModel, frames: int = 120, noise_px: float = 1.0,
                  active: int = 3, hold: int = 12, width: int = 640, height: int = 480,
                  max_yaw_deg: float = 25.0, still: bool = False, seed: int = 0) -> SyntheticSequence:
    """A head moving (yaw ± max_yaw, pitch ± 0.4·max_yaw, roll ± 0.2·max_yaw) about 60 cm from a
    camera of focal `width`, making expressions: every `hold` frames a new target with `active`
    observable shapes at random strengths in [0.2, 1], blended in with a cosine ramp.
    still=True keeps pose and weights constant (for jitter measurements)."""
    rng = np.random.default_rng(seed)
    k = len(model.names)
    obs = observable_shapes(model)
    K = np.array([[width, 0, width / 2], [0, width, height / 2], [0, 0, 1.0]])
    targets = np.zeros((frames // hold + 2, k))
    for row in targets[1:]:
        pick = rng.choice(np.flatnonzero(obs), size=active, replace=False)
        row[pick] = rng.uniform(0.2, 1.0, size=active)
    phase = np.arange(frames) / hold
    i0 = np.floor(phase).astype(int)
    ramp = 0.5 - 0.5 * np.cos(np.pi * (phase - i0))[:, None]
    weights = (1 - ramp) * targets[i0] + ramp * targets[i0 + 1]
    s = np.linspace(0, 2 * np.pi, frames)
    angles = np.radians(max_yaw_deg) * np.stack([0.4 * np.sin(2 * s), np.sin(s), 0.2 * np.sin(3 * s)], 1)
    shift = np.stack([3 * np.sin(s), 2 * np.cos(s), 60 + 5 * np.sin(0.5 * s)], 1)
    if still:
        weights[:] = targets[1]
        angles[:] = angles[frames // 3]
        shift[:] = shift[frames // 3]
    frontal = np.diag([1.0, -1.0, -1.0])
    Rs = np.stack([frontal @ cv2.Rodrigues(a)[0] for a in angles])
    points = model.landmarks(model.evaluate(weights.astype(np.float32)).astype(np.float64))  # (T, L, 3)
    cam = np.einsum("tij,tlj->tli", Rs, points) + shift[:, None]
    uv = cam[..., :2] / cam[..., 2:3] * (K[0, 0], K[1, 1]) + (K[0, 2], K[1, 2])
    uv = uv + rng.normal(0.0, noise_px, uv.shape)
    z = (cam[..., 2] - cam[..., 2].mean(axis=1, keepdims=True)) * K[0, 0] / shift[:, 2:3]
    landmarks = np.concatenate([uv, z[..., None]], axis=-1).astype(np.float32)
    return SyntheticSequence(landmarks, Rs, shift, weights, K, obs)


def rotation_error_deg(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """(..., 3, 3) pairs -> (...,) angle of Ra·Rbᵀ in degrees."""
    tr = np.einsum("...ij,...ij->...", Ra, Rb)
    return np.degrees(np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0)))
