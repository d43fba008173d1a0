"""The head texture from photos of a known head: seen where photographed, hair and skin elsewhere."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.facemodel.head import atlas_uv, build_head
from magicmirror.facemodel.library import load_builtin
from magicmirror.texture.head_fill import (
    hair_prior,
    head_texture,
    pad_head_texture,
    photo_hair_colour,
    texel_points,
)
from magicmirror.texture.head_render import TexturedMesh, render_head
from magicmirror.texture.render import orbit_camera

HAIR, SKIN = np.array([120.0, 60.0, 30.0]), np.array([210.0, 170.0, 150.0])


@pytest.fixture(scope="module")
def scene():
    model = load_builtin()
    head = build_head(model.neutral, model.triangles)
    part = head.part("head")
    size = 128
    points, _, _ = texel_points(head.grid, size)
    w = hair_prior(points, head)[..., None]
    truth = (w * HAIR + (1 - w) * SKIN).astype(np.uint8)
    face_tex = np.full((size, size, 3), SKIN, np.uint8)
    atlas = np.concatenate([face_tex, pad_head_texture(truth, size)], axis=1)
    uv, tri_uv = atlas_uv(head, model.uv, model.triangle_uv)
    mesh = TexturedMesh(part.vertices, part.triangles, uv[tri_uv], atlas)
    cameras, images = [], []
    for yaw in (0.0, 60.0, -60.0):
        cam = orbit_camera(part.vertices, yaw, 256)
        cameras.append(cam)
        images.append(render_head([mesh], yaw, 0.0, 256, background=(0, 200, 0))[0])
    return head, part, cameras, images


def test_every_texel_filled_and_photographed_colours_kept(scene):
    head, part, cameras, images = scene
    outline = np.tile(SKIN, (head.grid.shape[1], 1))
    tex = head_texture(images, cameras, head, part.vertices, outline, SKIN, size=128)
    assert tex.filled_fraction == 1.0 and tex.texture.shape == (128, 128, 3)
    assert 0.1 < tex.seen.mean() < 0.9
    np.testing.assert_allclose(tex.hair_rgb, HAIR, atol=45)  # shaded by the renderer's Lambert term
    points, _, t = texel_points(head.grid, 128)
    back = (points[..., 2] < head.shape.centre[2]) & (t > 0.3) & (tex.hair > 0.9)
    assert np.abs(tex.texture[back].astype(float) - tex.hair_rgb).max() < 60
    # green background never lands on the head
    assert (tex.texture[..., 1].astype(int) - tex.texture[..., 0] < 60).all()


def test_pad_keeps_the_size_and_wraps_the_azimuth():
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[:, :8] = 255
    padded = pad_head_texture(tex, 64)
    assert padded.shape == (64, 64, 3)
    assert padded[32, -1].max() == 255  # the right border repeats the left edge (u wraps)


def _photographed_head(hair, skin):
    """Three renders (green wall) of the template head painted hair / skin, with exact person masks."""
    model = load_builtin()
    head = build_head(model.neutral, model.triangles)
    part = head.part("head")
    points, _, _ = texel_points(head.grid, 128)
    w = hair_prior(points, head)[..., None]
    truth = (w * np.asarray(hair) + (1 - w) * np.asarray(skin)).astype(np.uint8)
    atlas = np.concatenate([np.full((128, 128, 3), skin, np.uint8), pad_head_texture(truth, 128)], axis=1)
    uv, tri_uv = atlas_uv(head, model.uv, model.triangle_uv)
    mesh = TexturedMesh(part.vertices, part.triangles, uv[tri_uv], atlas)
    cameras, images, masks = [], [], []
    for yaw in (0.0, 50.0, -50.0):
        cameras.append(orbit_camera(part.vertices, yaw, 256))
        image = render_head([mesh], yaw, 0.0, 256, background=(0, 200, 0))[0]
        images.append(image)
        masks.append((np.abs(image.astype(int) - (0, 200, 0)).sum(-1) > 30).astype(np.float32))
    return head, cameras, images, masks


def test_blond_hair_colour_comes_from_the_person_mask_beside_the_face():
    # Blond is as light as skin: only its chroma tells them apart (less red, more yellow).
    blond, skin = (214, 182, 120), (214, 158, 138)
    head, cameras, images, masks = _photographed_head(blond, skin)
    estimate = photo_hair_colour(images, cameras, head, masks)
    assert estimate is not None
    lab = lambda rgb: cv2.cvtColor(np.uint8([[rgb]]), cv2.COLOR_RGB2LAB)[0, 0].astype(float)  # noqa: E731
    # the renderer's Lambert term darkens the head; hue (a*, b*) must be the hair's, not the skin's
    est_ab, blond_ab, skin_ab = lab(np.uint8(estimate))[1:], lab(blond)[1:], lab(skin)[1:]
    assert np.linalg.norm(est_ab - blond_ab) < 0.5 * np.linalg.norm(blond_ab - skin_ab)
    np.testing.assert_allclose(estimate, blond, atol=40)
    assert photo_hair_colour(images, cameras, head, None) is None


def test_uv_texel_map_covers_every_texel():
    """A pack's own head uv (uv_texel_map): covered texels lie on their triangle, the others take
    the nearest covered texel's point, the join blends within join_cm of the outline, the free disc
    holds the cavity."""
    from magicmirror.texture.head_fill import free_texel_spot, uv_texel_map

    vertices = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0], [0.0, 10.0, 0.0]])
    triangles = np.array([[0, 1, 2], [0, 2, 3]])
    corner_uv = np.array([[[0.0, 0.0], [0.5, 0.0], [0.5, 0.5]], [[0.0, 0.0], [0.5, 0.5], [0.0, 0.5]]])
    spot, radius = free_texel_spot(corner_uv, 64)
    assert spot[0] > 0.5 and spot[1] > 0.5 and radius > 10  # the free upper right quarter
    outline = np.array([[0.0, 0.0, 0.0]])
    texels = uv_texel_map(vertices, triangles, corner_uv, 64, outline, np.array([[200.0, 10.0, 10.0]]), spot, 4.0)
    assert np.isfinite(texels.points).all() and texels.points.shape == (64, 64, 3)
    # texel (row 63 - y, col x) at uv ((x + 0.5) / 64, (y + 0.5) / 64) lies at 20 * uv cm on the square
    np.testing.assert_allclose(texels.points[63 - 10, 10], [20 * 10.5 / 64, 20 * 10.5 / 64, 0.0], atol=1e-4)
    np.testing.assert_allclose(texels.points[0, 63], [10.0, 10.0, 0.0], atol=0.2)  # uncovered: nearest covered
    assert np.allclose(np.abs(texels.normals[..., 2]), 1.0)
    assert texels.join[63, 0, 0] > 0.8 and texels.join[63 - 20, 20, 0] == 0.0
    assert texels.cavity.sum() > 30 and not texels.cavity[32:, :32].any()
