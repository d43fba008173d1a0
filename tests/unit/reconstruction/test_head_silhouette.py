"""Fitting the generated head to silhouettes: a synthetic person whose head is wider than the
template pulls the template's outline out, one whose cranium is much lower and narrower is scaled to
it first; unusable masks are left out."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.avatar.head_assets import cut_points
from magicmirror.facemodel.head import build_head, laplacian
from magicmirror.facemodel.library import load_builtin
from magicmirror.reconstruction.head_silhouette import (
    coarse_scale,
    fit_head_silhouettes,
    head_mask,
    iou,
    render_mask,
)
from magicmirror.texture.render import orbit_camera


@pytest.fixture(scope="module")
def setup():
    model = load_builtin()
    head = build_head(model.neutral, model.triangles)
    part = head.part("head")
    cameras = [orbit_camera(part.vertices, yaw, 320) for yaw in (0.0, 50.0, -50.0)]
    # The "person": the template with its cranium 12 % wider, rendered as a probability map.
    person = part.vertices.copy()
    centre = head.shape.cranium_centre
    up = person[:, 1] > head.chin_y
    person[up, 0] = centre[0] + 1.12 * (person[up, 0] - centre[0])
    probabilities = [render_mask(person, part.triangles, cam).astype(np.float32) for cam in cameras]
    return head, part, cameras, probabilities


def test_fit_pulls_the_outline_onto_the_silhouettes(setup):
    head, part, cameras, probabilities = setup
    masks = [head_mask(p, cam, cut_points(head)) for p, cam in zip(probabilities, cameras, strict=True)]
    fit = fit_head_silhouettes(part.vertices, part.triangles, head.movable(),
                               laplacian(len(part.vertices), part.triangles), cameras, masks)
    assert fit.views_used == [0, 1, 2] and not fit.rejected
    assert min(fit.iou_after) > max(fit.iou_before) - 0.02 and np.mean(fit.iou_after) > np.mean(fit.iou_before) + 0.02
    assert np.mean(fit.iou_after) > 0.93
    # bit-exact: the fit never writes the face's or the neck cut's vertices, it copies them
    np.testing.assert_array_equal(fit.vertices[:468], part.vertices[:468])  # the face stays
    np.testing.assert_array_equal(fit.vertices[head.still], part.vertices[head.still])


def test_a_much_lower_narrower_cranium_is_scaled_first(setup):
    """A tight hairstyle on a small skull: the person's cranium is 35 % lower and 10 % narrower
    than the template's above the ears. Moving outline vertices along their normals alone left
    the middle of the top up as a spike on such photos; the coarse per-axis scale finds the
    cranium's height and width first, and the fit ends close to the person's outline."""
    head, part, cameras, _ = setup
    person = part.vertices.copy()
    ear_y, centre_x = head.shape.ear_centre[1], head.shape.cranium_centre[0]
    up = person[:, 1] > ear_y
    person[up, 1] = ear_y + 0.65 * (person[up, 1] - ear_y)
    person[up, 0] = centre_x + 0.9 * (person[up, 0] - centre_x)
    views = [orbit_camera(person, yaw, 320, pitch_deg=pitch, fill=1.1)
             for yaw, pitch in ((0.0, 0.0), (30.0, 0.0), (-30.0, 0.0), (0.0, 20.0), (0.0, -20.0))]
    masks = [head_mask(render_mask(person, part.triangles, cam).astype(np.float32), cam, cut_points(head))
             for cam in views]
    voters = part.vertices[:, 1] > ear_y - 0.5 * head.shape.ear_axes[1]
    scaled, scales = coarse_scale(part.vertices, part.triangles, head.movable(), voters & head.movable(), views,
                                  masks)
    assert scales[1] == pytest.approx(0.65, abs=0.1) and scales[0] == pytest.approx(0.9, abs=0.1)
    # no triangle turned over: a fold under the rings kept next to the face showed as a dark patch
    t = part.triangles
    normal = lambda v: np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])  # noqa: E731
    assert np.einsum("fd,fd->f", normal(scaled), normal(part.vertices)).min() > 0
    fit = fit_head_silhouettes(part.vertices, part.triangles, head.movable(),
                               laplacian(len(part.vertices), part.triangles), views, masks, voters)
    assert np.mean(fit.iou_before) < 0.8 and np.median(fit.iou_after) > 0.9
    assert abs(fit.vertices[:, 1].max() - person[:, 1].max()) < 1.0  # the top came down whole


def test_unusable_views_are_left_out(setup):
    head, part, cameras, probabilities = setup
    cut_top = probabilities[0].copy()
    cut_top[:40] = 1.0  # hair running off the top of the frame
    masks = [None, head_mask(cut_top, cameras[0], cut_points(head)),
             head_mask(np.zeros_like(probabilities[2]), cameras[2], cut_points(head))]
    fit = fit_head_silhouettes(part.vertices, part.triangles, head.movable(),
                               laplacian(len(part.vertices), part.triangles), cameras, masks)
    assert fit.views_used == [] and set(fit.rejected) == {0, 1, 2}
    assert "cut off" in fit.rejected[1]
    np.testing.assert_array_equal(fit.vertices, part.vertices)  # bit-exact: the template is returned as it is


def test_iou():
    a = np.zeros((4, 4), bool)
    b = a.copy()
    a[:2], b[1:3] = True, True
    assert iou(a, b) == pytest.approx(4 / 12)
    assert iou(np.zeros((2, 2), bool), np.zeros((2, 2), bool)) == 0.0
