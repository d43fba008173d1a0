import cv2
import numpy as np

from magicmirror.reconstruction.displacement import (
    _normalize,
    align_patches,
    prepare_view,
    sample_bilinear,
)


def _patches(centres, size=7):
    o = np.arange(size) - (size - 1) / 2
    a, b = np.meshgrid(o, o, indexing="ij")
    return centres[:, None, :] + np.stack([a.ravel(), b.ravel()], axis=1)[None]


def test_gauss_newton_recovers_a_known_subpixel_shift(astronaut, rng):
    shift = np.array([1.4, -0.8])
    moved = cv2.warpAffine(astronaut, np.float32([[1, 0, shift[0]], [0, 1, shift[1]]]), (512, 512),
                           flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
    a, b = prepare_view(astronaut, 1.0, 1.0), prepare_view(moved, 1.0, 1.0)
    centres = rng.uniform([180, 60], [300, 220], size=(400, 2))  # the face and helmet: textured
    pts = _patches(centres)
    ref_n, sd = _normalize(sample_bilinear(a.grey, pts))
    textured = sd > 0.03
    du, ncc = align_patches(b, pts[textured], ref_n[textured], lambda_reg=1e-4, iterations=10)
    good = ncc > 0.9
    assert good.mean() > 0.8
    assert np.median(np.linalg.norm(du[good] - shift, axis=1)) < 0.1


def test_regularization_shrinks_the_shift(astronaut, rng):
    moved = cv2.warpAffine(astronaut, np.float32([[1, 0, 1.0], [0, 1, 0.0]]), (512, 512), flags=cv2.INTER_CUBIC)
    a, b = prepare_view(astronaut, 1.0, 1.0), prepare_view(moved, 1.0, 1.0)
    pts = _patches(rng.uniform([180, 60], [300, 220], size=(200, 2)))
    ref_n, _ = _normalize(sample_bilinear(a.grey, pts))
    weak, _ = align_patches(b, pts, ref_n, lambda_reg=1e-4, iterations=10)
    strong, _ = align_patches(b, pts, ref_n, lambda_reg=10.0, iterations=10)
    assert np.median(np.abs(strong[:, 0])) < 0.2 * np.median(np.abs(weak[:, 0]))


def test_sample_bilinear_handles_more_points_than_remap_rows():
    img = np.arange(64 * 64, dtype=np.float32).reshape(64, 64)
    pts = np.full((40_000, 2), [10.5, 20.5])  # a pixel centre: exact value
    assert np.all(sample_bilinear(img, pts) == img[20, 10])
