import cv2
import numpy as np
import pytest

from magicmirror.texture.morphology import dilate_binary


@pytest.mark.parametrize("shape", [cv2.MORPH_ELLIPSE, cv2.MORPH_RECT, cv2.MORPH_CROSS])
def test_dilation_is_cv2s_on_polygons_specks_and_borders(shape):
    rng = np.random.default_rng(shape)
    for _ in range(8):
        h, w = (int(s) for s in rng.integers(3, 160, size=2))
        mask = np.zeros((h, w), np.uint8)
        cv2.fillPoly(mask, [(rng.uniform(-0.3, 1.3, size=(7, 2)) * [w, h]).astype(np.int32)], 1)
        mask[rng.uniform(size=mask.shape) < 0.002] = 1
        kernel = cv2.getStructuringElement(shape, tuple(int(2 * r + 1) for r in rng.integers(0, 40, size=2)))
        np.testing.assert_array_equal(dilate_binary(mask, kernel), cv2.dilate(mask, kernel))


def test_empty_mask_stays_empty_and_even_or_holed_kernels_are_refused():
    assert not dilate_binary(np.zeros((9, 7), np.uint8), np.ones((5, 5), np.uint8)).any()
    with pytest.raises(ValueError):
        dilate_binary(np.ones((4, 4), np.uint8), np.ones((4, 3), np.uint8))
    with pytest.raises(ValueError):
        dilate_binary(np.ones((4, 4), np.uint8), np.array([[1, 0, 1]], np.uint8))
