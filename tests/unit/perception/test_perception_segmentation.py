"""Person segmentation on skimage's astronaut: the face and suit are the person, the wall is not."""

from __future__ import annotations

import numpy as np
import pytest
from skimage import data

from magicmirror.errors import InputError, ModelFilesMissing
from magicmirror.settings import get_settings


@pytest.fixture(scope="module")
def segmenter():
    from magicmirror.perception import create_segmenter

    try:
        return create_segmenter(get_settings().model_dir, threads=1)
    except ModelFilesMissing as exc:
        pytest.skip(str(exc))


FACE = (slice(90, 170), slice(190, 260))  # rows, cols of her face in the 512×512 photo
WALL = (slice(0, 60), slice(300, 370))  # the grey wall above her, left of the rocket
SUIT = (slice(330, 480), slice(60, 250))  # the orange suit


def test_probability_at_image_resolution(segmenter):
    image = data.astronaut()
    prob = segmenter(image)
    assert prob.shape == image.shape[:2] and prob.dtype == np.float32
    assert 0.0 <= prob.min() and prob.max() <= 1.0
    assert prob[FACE].mean() > 0.95
    assert prob[SUIT].mean() > 0.9
    assert prob[WALL].mean() < 0.05


def test_non_square_crop_keeps_the_face(segmenter):
    image = np.ascontiguousarray(data.astronaut()[:, 64:448])  # 512 × 384, portrait like a phone photo
    prob = segmenter(image)
    assert prob.shape == (512, 384)
    assert prob[FACE[0], slice(190 - 64, 260 - 64)].mean() > 0.95
    assert prob[WALL[0], slice(300 - 64, 370 - 64)].mean() < 0.05


@pytest.mark.parametrize("bad", [np.zeros((8, 8), np.uint8), np.zeros((8, 8, 4), np.uint8),
                                 np.zeros((8, 8, 3), np.float32), np.zeros((0, 8, 3), np.uint8)])
def test_bad_input_is_a_clear_error(segmenter, bad):
    with pytest.raises(InputError, match="segmentation"):
        segmenter(bad)
