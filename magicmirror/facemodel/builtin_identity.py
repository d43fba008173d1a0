"""The builtin pack's identity modes: smooth, region-based variations of a face, authored by hand.

Each mode is a (468, 3) displacement field in cm, model frame, scaled so that its coefficient ~ N(0, 1)
gives a plausible person (peak displacement at coefficient 1 is the mode's `peak`, in cm, about one
standard deviation of that feature in adults). Most modes are symmetric; a few low-frequency random
fields add mild asymmetry. Deterministic: the random fields come from a fixed seed.
"""

from __future__ import annotations

import numpy as np

from magicmirror.facemodel import anatomy as an
from magicmirror.facemodel.anatomy import Anatomy
from magicmirror.facemodel.symmetry import MIRROR, mirror_field

SEED = 468


def _gauss(v: np.ndarray, centre: np.ndarray, sigma: float) -> np.ndarray:
    return np.exp(-np.sum((v - centre) ** 2, axis=1) / (2 * sigma**2))


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _both(v: np.ndarray, idx: int, sigma: float) -> np.ndarray:
    """Gaussian weight around a vertex and its mirror image, (n,)."""
    return np.maximum(_gauss(v, v[idx], sigma), _gauss(v, v[idx] @ MIRROR, sigma))


def semantic_fields(v: np.ndarray, a: Anatomy) -> dict[str, tuple[np.ndarray, float]]:
    """Named unscaled fields (n, 3) with their peak displacement in cm at coefficient 1."""
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    sx = np.sign(x)
    eye_l = v[np.concatenate([a.left.upper_lid, a.left.lower_lid])].mean(axis=0)
    eye_r = eye_l @ MIRROR
    eye_w = np.maximum(_gauss(v, eye_l, 1.3), _gauss(v, eye_r, 1.3))
    eye_c = np.where(x[:, None] > 0, eye_l, eye_r)
    brow_y = v[np.concatenate([a.left.brow, a.right.brow]), 1].mean()
    mouth_c = v[[an.STOMION_UP, an.STOMION_DOWN]].mean(axis=0)
    nose_w = _gauss(v, v[an.NOSE_TIP], 1.6)
    below_mouth = _smoothstep((mouth_c[1] - y) / 3.0)
    above_brow = _smoothstep((y - brow_y) / 3.0)
    zero = np.zeros_like(x)
    lip_dist = np.linalg.norm(v[:, None, :] - v[None, a.lips, :], axis=2).min(axis=1)
    lips = np.exp(-(lip_dist**2) / (2 * 0.5**2))
    lip_dir = np.tanh((y - mouth_c[1]) / 0.3)
    fields = {
        "face_width": (np.column_stack([x, zero, zero]), 0.45),
        "face_height": (np.column_stack([zero, y - eye_l[1], zero]), 0.50),
        "face_depth": (np.column_stack([zero, zero, z - z.min()]), 0.45),
        "jaw_width": (np.column_stack([x * below_mouth, zero, zero]), 0.45),
        "jaw_angle": (
            np.column_stack([sx, zero, -0.3 * np.ones_like(x)]) * _both(v, an.JAW_ANGLE_L, 2.2)[:, None],
            0.40,
        ),
        "chin_length": (np.column_stack([zero, -np.ones_like(x), zero]) * _gauss(v, v[an.CHIN], 2.2)[:, None], 0.40),
        "chin_protrusion": (np.column_stack([zero, zero, np.ones_like(x)]) * _gauss(v, v[an.CHIN], 2.0)[:, None], 0.35),
        "nose_protrusion": (np.column_stack([zero, -0.2 * np.ones_like(x), np.ones_like(x)]) * nose_w[:, None], 0.35),
        "nose_width": (np.column_stack([x, zero, zero]) * _both(v, an.ALA_L, 1.2)[:, None], 0.25),
        "nose_bridge": (np.column_stack([zero, zero, np.ones_like(x)]) * _gauss(v, v[6], 1.3)[:, None], 0.25),
        "nose_length": (
            np.column_stack([zero, -np.ones_like(x), zero]) * _gauss(v, v[an.NOSE_TIP], 1.4)[:, None],
            0.25,
        ),
        "eye_size": ((v - eye_c) * eye_w[:, None], 0.12),
        "eye_spacing": (np.column_stack([sx, zero, zero]) * eye_w[:, None], 0.25),
        "eye_height": (np.column_stack([zero, np.ones_like(x), zero]) * eye_w[:, None], 0.20),
        "eye_depth": (np.column_stack([zero, zero, -np.ones_like(x)]) * eye_w[:, None], 0.20),
        "brow_ridge": (
            np.column_stack([zero, zero, np.ones_like(x)]) * _both(v, a.left.brow[len(a.left.brow) // 2], 1.5)[:, None],
            0.25,
        ),
        "brow_height": (
            np.column_stack([zero, np.ones_like(x), zero]) * _both(v, a.left.brow[len(a.left.brow) // 2], 1.4)[:, None],
            0.25,
        ),
        "cheekbones": (
            np.column_stack([0.6 * sx, zero, np.ones_like(x)]) * _both(v, an.CHEEKBONE_L, 1.8)[:, None],
            0.30,
        ),
        "cheek_fullness": (
            np.column_stack([sx, zero, 0.8 * np.ones_like(x)]) * _both(v, an.CHEEK_L, 2.2)[:, None],
            0.35,
        ),
        "lip_fullness": (np.column_stack([zero, lip_dir * lips, 0.6 * lips]), 0.15),
        "mouth_width": (np.column_stack([(x - mouth_c[0]) * _gauss(v, mouth_c, 1.8), zero, zero]), 0.30),
        "mouth_height": (np.column_stack([zero, np.ones_like(x), zero]) * _gauss(v, mouth_c, 1.8)[:, None], 0.30),
        "forehead_height": (np.column_stack([zero, (y - brow_y) * above_brow, zero]), 0.35),
        "forehead_slope": (np.column_stack([zero, zero, -(y - brow_y) * above_brow]), 0.30),
        "temple_width": (np.column_stack([sx, zero, zero]) * _both(v, an.TEMPLE_L, 2.5)[:, None], 0.30),
        "lower_face_depth": (np.column_stack([zero, zero, np.ones_like(x)]) * below_mouth[:, None], 0.35),
    }
    return fields


def random_fields(v: np.ndarray, sigma_pairing: np.ndarray, count: int, symmetric: bool,
                  rng: np.random.Generator) -> list[np.ndarray]:
    """Low-frequency random fields: sums of three Gaussian bumps (sigma 2.5-4.5 cm, random direction)."""
    out = []
    for _ in range(count):
        f = np.zeros_like(v)
        for _ in range(3):
            c = v[rng.integers(len(v))]
            d = rng.normal(size=3)
            f += _gauss(v, c, rng.uniform(2.5, 4.5))[:, None] * d / np.linalg.norm(d)
        if symmetric:
            f = (f + mirror_field(f, sigma_pairing)) / 2
        out.append(f)
    return out


def _scaled(field: np.ndarray, peak: float) -> np.ndarray:
    return field * (peak / max(np.linalg.norm(field, axis=1).max(), 1e-12))


def identity_modes(neutral: np.ndarray, a: Anatomy, sigma: np.ndarray,
                   n_random_sym: int = 10, n_random_asym: int = 4) -> tuple[np.ndarray, list[str]]:
    """(k, 468, 3) float64 modes and their names: semantic first, then random fields."""
    v = np.asarray(neutral, dtype=np.float64)
    rng = np.random.default_rng(SEED)
    modes, names = [], []
    for name, (field, peak) in semantic_fields(v, a).items():
        modes.append(_scaled(field, peak))
        names.append(name)
    for i, f in enumerate(random_fields(v, sigma, n_random_sym, True, rng)):
        modes.append(_scaled(f, 0.30))
        names.append(f"smooth_sym_{i}")
    for i, f in enumerate(random_fields(v, sigma, n_random_asym, False, rng)):
        modes.append(_scaled(f, 0.15))
        names.append(f"smooth_asym_{i}")
    return np.stack(modes), names
