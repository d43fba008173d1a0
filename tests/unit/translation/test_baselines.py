import numpy as np

from magicmirror.translation.baselines import LandmarkLaplacianBaseline, edfm
from magicmirror.translation.landmarks import landmark_gather


def test_edfm_scales_the_deviation(tiny_model):
    v = tiny_model.neutral + tiny_model.identity_modes[0]
    np.testing.assert_allclose(edfm(v, tiny_model.neutral, 1.0), v, atol=1e-6)
    np.testing.assert_allclose(edfm(v, tiny_model.neutral, 2.0) - tiny_model.neutral,
                               2 * tiny_model.identity_modes[0], atol=1e-5)


def test_landmark_laplacian_baseline(tiny_model):
    idx, w = landmark_gather(tiny_model.triangles, tiny_model.landmark_triangles, tiny_model.landmark_barycentric,
                             np.arange(0, 468, 20))
    v = (tiny_model.neutral + tiny_model.identity_modes[1]).astype(np.float64)
    same = LandmarkLaplacianBaseline(tiny_model.neutral, tiny_model.triangles, idx, w, gain=1.0)
    np.testing.assert_allclose(same(v), v, atol=1e-4)  # targets = current landmarks: no change
    more = LandmarkLaplacianBaseline(tiny_model.neutral, tiny_model.triangles, idx, w, gain=2.0)
    out = more(v)
    lm_in, lm_out = same.c @ v, same.c @ out
    target = same.mean_lm + 2 * (lm_in - same.mean_lm)
    assert np.abs(lm_out - target).mean() < 0.5 * np.abs(lm_in - target).mean()
