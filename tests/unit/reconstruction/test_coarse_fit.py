import numpy as np
from scipy.spatial.transform import Rotation

from magicmirror.reconstruction.coarse_fit import fit_coarse, reprojection_error_iod, view_iod_px


def _scene(model, rng, cameras, yaws=(-30, 0, 25, 40), noise_px=0.0):
    alpha = rng.normal(size=20) * 0.8
    shape = model.shape(identity=np.concatenate([alpha, np.zeros(model.identity_modes.shape[0] - 20)]))
    L = model.landmark_vertices(shape.astype(np.float64))
    cams = cameras(yaws)
    lms = [np.concatenate([c.project(L)[0] + rng.normal(scale=noise_px, size=(468, 2)), np.zeros((468, 1))], 1)
           for c in cams]
    return L, cams, lms


def test_recovers_poses_focal_and_shape_from_exact_landmarks(builtin, rng, cameras):
    L, cams, lms = _scene(builtin, rng, cameras)
    fit = fit_coarse(builtin, lms, [(c.width, c.height) for c in cams], focal_prior=1.0)
    assert fit.view_error.max() < 0.004, fit.view_error
    assert abs(fit.focal_factor - 1.3) / 1.3 < 0.1
    for est, true in zip(fit.cameras, cams, strict=True):
        angle = np.degrees(Rotation.from_matrix(est.R @ true.R.T).magnitude())
        assert angle < 2.0
    # the shape up to the depth/focal ambiguity: landmark positions relative to their centroid
    a, b = fit.landmarks3d - fit.landmarks3d.mean(0), L - L.mean(0)
    assert np.sqrt(((a - b) ** 2).sum(1).mean()) < 0.3  # cm


def test_error_is_a_fraction_of_interocular_distance(builtin, rng, cameras):
    L, cams, lms = _scene(builtin, rng, cameras, noise_px=1.5)
    iod = view_iod_px(L, cams)
    err = reprojection_error_iod(L, cams, lms)
    # mean |N(0, 1.5² I₂)| = 1.5·sqrt(π/2)
    np.testing.assert_allclose(err * iod, 1.5 * np.sqrt(np.pi / 2), rtol=0.1)
    fit = fit_coarse(builtin, lms, [(c.width, c.height) for c in cams])
    assert np.all(fit.view_error < 1.3 * err)
