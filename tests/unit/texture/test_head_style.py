"""The head texture drawn like the face: the face's photo-to-style colour change carried to the head."""

from __future__ import annotations

import cv2
import numpy as np

from magicmirror.texture.head_style import face_tone_map, style_like_face
from magicmirror.texture.stylize import NAMED_STYLES, BuiltinStylizer

SKIN, HAIR = (196, 150, 128), (200, 172, 110)


def _lab(rgb) -> np.ndarray:
    return cv2.cvtColor(np.clip(np.asarray(rgb, np.float32), 0, 255).reshape(-1, 1, 3) / 255.0,
                        cv2.COLOR_RGB2LAB).reshape(-1, 3)


def _photo_face(size: int = 128) -> np.ndarray:
    """A skin-coloured photo texture lit from one side, with pore noise."""
    rng = np.random.default_rng(1)
    light = np.linspace(0.7, 1.1, size)[None, :, None]
    noise = 1.0 + 0.04 * rng.standard_normal((size, size, 1))
    return np.clip(np.asarray(SKIN, float) * light * noise, 0, 255).astype(np.uint8)


def test_head_skin_takes_the_styled_faces_colour_and_hair_keeps_its_hue():
    photo = _photo_face()
    styled = BuiltinStylizer(NAMED_STYLES["cel"]).stylize(photo)
    face = np.ones(photo.shape[:2], bool)
    tone = face_tone_map(photo, styled, face)
    head = np.zeros((64, 64, 3))
    head[:32], head[32:] = HAIR, np.median(photo.reshape(-1, 3), axis=0)  # hair over the photo's skin
    out = style_like_face(head, tone, np.asarray(HAIR, float))
    styled_skin = np.median(_lab(styled[face]), axis=0)
    before = np.linalg.norm(np.median(_lab(head[40:]), axis=0) - styled_skin)
    after = np.linalg.norm(np.median(_lab(out[40:]), axis=0) - styled_skin)
    assert before > 8.0 and after < 0.4 * before, (before, after)  # the head's skin is the face's palette
    hair_ab = np.median(_lab(out[:24]), axis=0)[1:]
    np.testing.assert_allclose(hair_ab, _lab(HAIR)[0, 1:], atol=2.0)  # blond stays blond, not skin-pink


def test_no_face_no_map():
    photo = _photo_face(32)
    assert face_tone_map(photo, photo, np.zeros((32, 32), bool)) is None
