"""The head texture drawn like the face: the face's photo-to-style colour change (fitted on the face
region) applied to the head's photo colours, and the photo's fine detail flattened, so hair, ears,
neck and the back of the head match the stylized face instead of showing raw photo colour.

The drawn styles are made of a tone and colour change (flattened light, auto tone, saturation,
palette) and lines; a per-channel Lab affine map (centre and spread matched, after Reinhard et al.) fitted
on the face's own photo / styled texel pairs carries the first to any texel. Images (h, w, 3) RGB.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MIN_FACE_TEXELS = 50
SMOOTH_PASSES = 2  # bilateral passes over the head: the face's styles flatten skin texture likewise


@dataclass(frozen=True)
class FaceToneMap:
    """Per-channel OpenCV 8-bit Lab statistics (3,) of the face's photo and styled texels: medians
    (a palette's flat areas make means land between its colours) and standard deviations."""

    photo_mean: np.ndarray
    photo_std: np.ndarray
    styled_mean: np.ndarray
    styled_std: np.ndarray

    def apply(self, rgb: np.ndarray, keep: np.ndarray | float = 0.0) -> np.ndarray:
        """(..., 3) float RGB in [0, 255] -> float RGB: the face's colour change applied, blended
        back to the input where keep (...,) in [0, 1] is 1."""
        lab = _lab8(rgb)
        out = (lab - self.photo_mean) * (self.styled_std / self.photo_std) + self.styled_mean
        k = np.broadcast_to(np.asarray(keep, np.float64), np.shape(rgb)[:-1]).reshape(-1, 1)
        return _rgb(k * lab + (1.0 - k) * out).reshape(np.shape(rgb))


def _lab8(rgb: np.ndarray) -> np.ndarray:
    flat = np.clip(np.asarray(rgb, np.float64), 0, 255).astype(np.uint8).reshape(-1, 1, 3)
    return cv2.cvtColor(flat, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float64)


def _rgb(lab8: np.ndarray) -> np.ndarray:
    flat = np.clip(lab8, 0, 255).astype(np.uint8).reshape(-1, 1, 3)
    return cv2.cvtColor(flat, cv2.COLOR_LAB2RGB).reshape(-1, 3).astype(np.float64)


def face_tone_map(photo: np.ndarray, styled: np.ndarray, face_mask: np.ndarray) -> FaceToneMap | None:
    """The map from the face texture's photo colours (S, S, 3) uint8 to its styled ones over
    face_mask (S, S) bool; None when the face has under MIN_FACE_TEXELS texels. Spreads are
    clamped to [0.5, 2] of the photo's: a palette can shrink a channel, never invert it."""
    if int(face_mask.sum()) < MIN_FACE_TEXELS:
        return None
    p, s = _lab8(photo[face_mask]), _lab8(styled[face_mask])
    p_std = np.maximum(p.std(axis=0), 1.0)
    s_std = np.clip(s.std(axis=0), 0.5 * p_std, 2.0 * p_std)
    return FaceToneMap(np.median(p, axis=0), p_std, np.median(s, axis=0), s_std)


def hair_likeness(rgb: np.ndarray, hair_rgb: np.ndarray, skin_lab8: np.ndarray) -> np.ndarray:
    """(...,) in [0, 1]: 1 where an RGB colour (..., 3) is nearer the hair colour than the skin's
    (OpenCV 8-bit Lab skin_lab8 (3,)), 0 where nearer the skin, ramped between 30 % and 70 %."""
    lab = _lab8(rgb)
    d_hair = np.linalg.norm(lab - _lab8(hair_rgb)[0], axis=-1)
    d_skin = np.linalg.norm(lab - skin_lab8, axis=-1)
    ratio = d_skin / np.maximum(d_skin + d_hair, 1e-6)
    return np.clip((ratio - 0.3) / 0.4, 0.0, 1.0).reshape(np.shape(rgb)[:-1])


def style_like_face(head_rgb: np.ndarray, tone: FaceToneMap, hair_rgb: np.ndarray, scale: float = 1.0
                    ) -> np.ndarray:
    """(S, S, 3) float RGB head texture -> float RGB: flattened (SMOOTH_PASSES bilateral passes, at
    `scale` x 512-pixel lengths); its skin-coloured texels given the face's colour change, its
    hair-coloured ones (hair_likeness to hair_rgb (3,)) left in their own colour: the face's skin
    map would turn blond hair pink and black hair grey."""
    out = np.clip(head_rgb, 0, 255).astype(np.uint8)
    d = max(5, int(round(9 * scale)) | 1)
    for _ in range(SMOOTH_PASSES):
        out = cv2.bilateralFilter(out, d, 30.0, 4.0 * scale)
    flat = out.astype(np.float64)
    return tone.apply(flat, hair_likeness(flat, hair_rgb, tone.photo_mean))
