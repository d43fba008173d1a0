import numpy as np

from magicmirror.reconstruction.bundle_adjustment import Observations, bundle_adjust
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.reconstruction.coarse_fit import view_iod_px


def test_bundle_adjustment_recovers_perturbed_points_and_poses(builtin, rng, cameras):
    points = builtin.neutral.astype(np.float64)[::3]
    cams = cameras((-35, -10, 15, 40))
    view = np.repeat(np.arange(len(cams)), len(points))
    point = np.tile(np.arange(len(points)), len(cams))
    uv = np.concatenate([c.project(points)[0] for c in cams])
    obs = Observations(point, view, uv, np.ones(len(point)))
    noisy = points + rng.normal(scale=0.15, size=points.shape)
    bad = [ViewCamera(c.K, c.R, c.t + rng.normal(scale=0.3, size=3), c.width, c.height) for c in cams]
    iod = view_iod_px(builtin.landmark_vertices(builtin.neutral.astype(np.float64)), cams)
    res = bundle_adjust(noisy, bad, 1.3, obs, iod, sigma_point=5.0, max_nfev=50)
    assert res.cost_after < 0.01 * res.cost_before
    err = np.concatenate([np.linalg.norm(c.project(res.points[point[view == j]])[0] - uv[view == j], axis=1)
                          for j, c in enumerate(res.cameras)])
    assert err.mean() < 0.1  # px
    assert abs(res.focal_factor - 1.3) < 0.05


def test_points_seen_once_stay_at_their_prior(builtin, cameras):
    points = builtin.neutral.astype(np.float64)[:50]
    cams = cameras((-20, 20))
    obs = Observations(np.arange(50), np.zeros(50, int), cams[0].project(points)[0] + 3.0, np.ones(50))
    iod = np.array([100.0, 100.0])
    res = bundle_adjust(points, cams, 1.3, obs, iod)
    # one view cannot move a point in depth: displacements stay within the image plane's reach
    assert np.isfinite(res.points).all()
    assert np.linalg.norm(res.points - points, axis=1).max() < 2.0
