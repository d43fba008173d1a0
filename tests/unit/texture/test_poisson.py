import numpy as np

from magicmirror.texture.poisson import poisson_fuse


def _gradient_image(h, w, offset=0.0):
    y, x = np.mgrid[0:h, 0:w] / max(h, w)
    img = np.stack([0.3 + 0.3 * x, 0.2 + 0.4 * y, 0.5 + 0.2 * np.sin(6 * x)], axis=-1)
    return (img + offset).astype(np.float32)


def test_one_view_everywhere_is_reproduced():
    img = _gradient_image(48, 48)
    out = poisson_fuse(img[None], np.zeros((48, 48), int), np.ones((48, 48), bool), np.full(3, 0.5))
    np.testing.assert_allclose(out, img, atol=2e-3)


def test_seam_between_offset_views_vanishes_and_gradients_are_kept():
    h, w = 40, 60
    a, b = _gradient_image(h, w), _gradient_image(h, w, offset=0.2)
    labels = np.zeros((h, w), int)
    labels[:, w // 2:] = 1
    out = poisson_fuse(np.stack([a, b]), labels, np.ones((h, w), bool), np.full(3, 0.5))
    jump = np.abs(out[:, w // 2] - out[:, w // 2 - 1]).max()
    assert jump < 0.02                                   # composite jumps by 0.2 there
    inner = np.abs(np.diff(out, axis=1) - np.diff(a, axis=1))[:, : w // 2 - 2].max()
    assert inner < 0.01


def test_unseen_hole_is_filled_between_its_borders_and_gutters_are_extended():
    h, w = 64, 64
    img = _gradient_image(h, w)
    labels = np.zeros((h, w), int)
    labels[20:40, 20:40] = -1
    domain = np.ones((h, w), bool)
    domain[:, 60:] = False
    out = poisson_fuse(img[None], labels, domain, np.full(3, 0.9))
    hole = out[22:38, 22:38]
    border = np.concatenate([img[19, 20:40], img[40, 20:40], img[20:40, 19], img[20:40, 40]])
    assert (hole >= border.min(axis=0) - 0.05).all() and (hole <= border.max(axis=0) + 0.05).all()
    np.testing.assert_allclose(out[:, 60:], out[:, 59:60].repeat(4, axis=1), atol=1e-6)


def test_large_grid_takes_the_multilevel_path_and_matches_a_single_view():
    img = _gradient_image(300, 300)
    out = poisson_fuse(img[None], np.zeros((300, 300), int), np.ones((300, 300), bool), np.full(3, 0.5))
    assert np.abs(out - img).max() < 0.01
