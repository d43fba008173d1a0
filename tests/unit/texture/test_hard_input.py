"""The texture stage on hard input, with a generated person (texture/synthetic.py) whose truth is
known: a wall behind a misregistered face, strong side light, one over-exposed view, a hand over
the face in one view, views with different exposure and white balance."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.texture import build_texture
from magicmirror.texture import synthetic as synth
from magicmirror.texture.build import restyle
from magicmirror.texture.metrics import background_leak, defect_share, seam_delta_e
from magicmirror.texture.stylize import NAMED_STYLES
from magicmirror.texture.uv_layout import choose_layout

YAWS = (0.0, 25.0, -25.0, 50.0, -50.0)
SIZE = 256


@pytest.fixture(scope="module")
def person():
    """(vertices, triangles, layout, landmarks, painted texture) of the generated person."""
    from magicmirror.facemodel.library import load_face_model

    model = load_face_model("builtin")
    v = model.neutral.astype(np.float64)
    layout = choose_layout(v, model.triangles, model.uv, model.triangle_uv)
    landmarks = model.landmark_vertices(v)
    return v, model.triangles, layout, landmarks, synth.painted_face(v, model.triangles, layout, landmarks, 256)


def _build(person, images, cameras, masks, style="none"):
    v, t, layout, landmarks, _ = person
    return build_texture(images, cameras, v, t, layout.uv, layout.triangle_uv, style=style, size=SIZE,
                         person_masks=masks, landmarks=landmarks)


def test_the_wall_stays_off_the_skin_when_the_cameras_are_off_by_8_px(person):
    v, t, layout, _, texture = person
    images, cameras, masks = synth.photograph(v, t, layout, texture, YAWS, 320)
    off = [synth.nudged(c, 8.0 if i % 2 else -8.0) for i, c in enumerate(cameras)]
    masked = _build(person, images, off, masks)
    unmasked = _build(person, images, off, None)
    assert background_leak(unmasked.labels, unmasked.source_pixel, masks) > 0.003  # the hazard is real
    assert background_leak(masked.labels, masked.source_pixel, masks) <= 0.001
    assert masked.fill_fraction > 0.85


def test_strong_side_light_leaves_no_seams_in_any_style(person):
    v, t, layout, _, texture = person
    lit = synth.lit_texture(texture, v, t, layout, np.array([1.0, 0.2, 0.35]), ambient=0.15)
    images, cameras, masks = synth.photograph(v, t, layout, lit, YAWS, 320)
    result = _build(person, images, cameras, masks, style="cel")
    assert len(result.views_used) >= 3
    assert seam_delta_e(result.photo_texture, result.labels)["boundary"] <= 2.0
    for style in NAMED_STYLES:
        figures = seam_delta_e(restyle(result, style), result.labels)
        assert figures["boundary"] <= figures["within"] + 1.0, (style, figures)


def test_one_over_exposed_view_gives_no_more_than_2_percent_of_the_texels(person):
    v, t, layout, _, texture = person
    images, cameras, masks = synth.photograph(v, t, layout, texture, YAWS, 320)
    images[0] = np.clip(images[0].astype(np.float32) * 2.2, 0, 255).astype(np.uint8)
    clipped = (images[0] >= 250).any(axis=2) & (masks[0] > 0.5)
    assert clipped.mean() > 0.2  # most of the face is blown out in that view
    result = _build(person, images, cameras, masks)
    assert defect_share(result.labels, result.source_pixel, 0, clipped, result.face_mask) <= 0.02
    assert result.rejected["clipped"] > 0


def test_a_hand_over_the_face_in_one_view_gives_no_more_than_2_percent_of_the_texels(person):
    v, t, layout, _, texture = person
    images, cameras, masks = synth.photograph(v, t, layout, texture, YAWS, 320)
    hand = np.zeros((320, 320), np.uint8)
    cv2.ellipse(hand, (150, 120), (55, 80), 15, 0, 360, 1, -1)  # over the brow, eye and cheek: 3.8 % of the
    # texels would come from it without the consensus test
    hand = hand > 0
    rng = np.random.default_rng(3)
    images[0][hand] = np.clip(np.array([196, 132, 104]) + rng.normal(0, 4, (hand.sum(), 3)), 0, 255)
    masks[0] = np.maximum(masks[0], hand.astype(np.float32))  # segmentation counts the hand as the person
    result = _build(person, images, cameras, masks)
    assert result.rejected["occluder"] > 0
    assert defect_share(result.labels, result.source_pixel, 0, hand, result.face_mask) <= 0.02


def test_harmonization_halves_the_disagreement_of_views_exposed_differently(person):
    v, t, layout, _, texture = person
    images, cameras, masks = synth.photograph(v, t, layout, texture, YAWS, 320)
    gains = ((1.0, 1.0, 1.0), (0.75, 0.8, 0.9), (1.2, 1.1, 0.95), (0.9, 1.0, 1.2), (1.15, 0.95, 0.85))
    images = [np.clip(im * np.array(g), 0, 255).astype(np.uint8) for im, g in zip(images, gains, strict=True)]
    result = _build(person, images, cameras, masks)
    before, after = result.overlap_delta_e
    assert after <= 0.5 * before, (before, after)
    seen = result.face_mask & (result.labels >= 0)
    err = np.abs(result.photo_texture.astype(float) - texture.astype(float))[seen].mean()
    assert err < 12.0  # the reference (front) view's exposure is kept


def test_cel_skin_under_strong_side_light_has_no_dark_band(person):
    # The photo's deep shadow side must not become a dark palette band (it reads as a bruise):
    # the skin's lightness stays within a few tones of its median; dark is left to the lines.
    v, t, layout, _, texture = person
    lit = synth.lit_texture(texture, v, t, layout, np.array([1.0, 0.2, 0.35]), ambient=0.15)
    images, cameras, masks = synth.photograph(v, t, layout, lit, YAWS, 320)
    result = _build(person, images, cameras, masks, style="cel")
    skin = (np.abs(texture.astype(int) - synth.SKIN).sum(-1) < 20) & result.face_mask
    lightness = cv2.cvtColor(result.texture, cv2.COLOR_RGB2LAB)[..., 0][skin].astype(float)
    assert np.mean(lightness < np.median(lightness) - 40) < 0.002  # 5.7 % before shadow compression
    assert np.percentile(lightness, 2) > np.median(lightness) - 30
