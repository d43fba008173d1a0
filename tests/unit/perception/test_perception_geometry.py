"""ROIs, anchors and suppression: exact answers on constructed input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.perception.detector import FULL_RANGE, SHORT_RANGE, make_anchors, weighted_nms
from magicmirror.perception.face import Roi, bbox_of, roi_from_keypoints, roi_from_landmarks
from magicmirror.perception.landmarker import crop_roi


def test_anchor_layout_matches_the_models():
    short = make_anchors(SHORT_RANGE.grids)
    assert short.shape == (896, 2)
    np.testing.assert_allclose(short[0], [1 / 32, 1 / 32])
    np.testing.assert_allclose(short[1], short[0])  # 2 anchors per 16×16 cell
    np.testing.assert_allclose(short[2], [3 / 32, 1 / 32])
    np.testing.assert_allclose(short[512], [1 / 16, 1 / 16])  # first 8×8 cell
    np.testing.assert_allclose(short[-1], [15 / 16, 15 / 16])
    full = make_anchors(FULL_RANGE.grids)
    assert full.shape == (2304, 2)
    np.testing.assert_allclose(full[48], [1 / 96, 3 / 96])


def test_weighted_nms_merges_overlaps_and_keeps_the_rest():
    boxes = np.array([[0, 0, 10, 10], [1, 0, 11, 10], [50, 50, 60, 60]], float)
    kps = boxes[:, None, :2].repeat(6, axis=1)
    scores = np.array([0.9, 0.6, 0.8])
    out = weighted_nms(boxes, kps, scores, 0.3)
    assert [round(s, 3) for s, _, _ in out] == [0.9, 0.8]
    np.testing.assert_allclose(out[0][1], [0.4, 0, 10.4, 10])  # (0.9·0 + 0.6·1) / 1.5
    np.testing.assert_allclose(out[1][1], boxes[2])
    plain = weighted_nms(boxes, kps, scores, 0.3, weighted=False)
    np.testing.assert_allclose(plain[0][1], boxes[0])


def test_roi_maps_crop_centre_and_axes():
    roi = Roi(100.0, 50.0, 96.0, np.pi / 2)
    m = roi.crop_to_image(192)
    np.testing.assert_allclose(m @ [96, 96, 1], [100, 50])
    # crop +x (the face's right-pointing axis) turns to image +y for a 90° roll
    np.testing.assert_allclose(m @ [192, 96, 1] - m @ [96, 96, 1], [0, 48], atol=1e-9)


def test_roi_from_landmarks_recovers_roll_and_extent():
    rng = np.random.default_rng(0)
    upright = rng.uniform(-40, 40, (468, 2))
    upright[33], upright[263] = [-30, 0], [30, 0]
    angle = 0.4
    c, s = np.cos(angle), np.sin(angle)
    pts = upright @ np.array([[c, -s], [s, c]]).T + [200, 150]
    roi = roi_from_landmarks(pts)
    assert roi.angle == pytest.approx(angle)
    extent = np.ptp(upright, axis=0).max()
    assert roi.size == pytest.approx(1.5 * extent)
    centre_upright = (upright.min(axis=0) + upright.max(axis=0)) / 2
    expected = np.array([[c, -s], [s, c]]) @ centre_upright + [200, 150]
    np.testing.assert_allclose([roi.cx, roi.cy], expected)


def test_roi_from_keypoints_levels_the_eyes():
    roi = roi_from_keypoints(np.array([10.0, 20.0]), 40.0, np.array([0.0, 0.0]), np.array([10.0, -10.0]))
    assert roi.angle == pytest.approx(-np.pi / 4) and roi.size == pytest.approx(60.0)


def test_crop_samples_where_the_matrix_says():
    """A bright pixel in the image appears at the crop position the inverse affine predicts."""
    image = np.zeros((300, 300, 3), np.uint8)
    image[120, 170] = 255  # pixel centre (170.5, 120.5) in our continuous frame
    roi = Roi(150.0, 140.0, 192.0, 0.3)
    crop, m = crop_roi(image, roi)
    ys, xs = np.nonzero(crop[:, :, 0])
    w = crop[ys, xs, 0].astype(float)
    centre_crop = np.array([(xs + 0.5) @ w, (ys + 0.5) @ w]) / w.sum()
    np.testing.assert_allclose(m[:, :2] @ centre_crop + m[:, 2], [170.5, 120.5], atol=0.05)


def test_bbox_of():
    np.testing.assert_allclose(bbox_of(np.array([[1, 5, 0], [3, 2, 9]], float)), [1, 2, 3, 5])


def test_a_crop_of_the_half_size_image_matches_the_full_size_crop():
    """crop_roi with scale 2 on a 2x-reduced image samples the same frame points as on the frame."""
    yy, xx = np.mgrid[0:400, 0:400].astype(np.float32)
    image = np.dstack([np.sin(xx / 23.0) * 100 + 120, np.cos(yy / 17.0) * 100 + 120, (xx + yy) / 4]).astype(np.uint8)
    half = cv2.resize(image, (200, 200), interpolation=cv2.INTER_AREA)
    roi = Roi(210.0, 190.0, 300.0, 0.2)
    full_crop, m_full = crop_roi(image, roi)
    half_crop, m_half = crop_roi(half, roi, scale=2.0)
    np.testing.assert_array_equal(m_full, m_half)
    assert np.abs(full_crop.astype(int) - half_crop.astype(int)).mean() < 2.0
