import numpy as np

from magicmirror.texture.raster import coverage_count, rasterize


def test_triangle_pixel_count_matches_area_and_barycentrics_rebuild_centres():
    pts = np.array([[3.2, 4.1], [60.7, 10.3], [20.5, 50.9]])
    r = rasterize(pts, np.array([[0, 1, 2]]), 64, 64)
    e1, e2 = pts[1] - pts[0], pts[2] - pts[0]
    area = 0.5 * abs(e1[0] * e2[1] - e1[1] * e2[0])
    assert abs(r.mask.sum() - area) < 0.05 * area
    ys, xs = np.nonzero(r.mask)
    rebuilt = r.barycentric[ys, xs].astype(np.float64) @ pts
    np.testing.assert_allclose(rebuilt, np.stack([xs + 0.5, ys + 0.5], axis=1), atol=1e-3)


def test_nearer_triangle_wins_the_z_buffer():
    pts = np.array([[0, 0], [32, 0], [0, 32], [0, 0], [32, 0], [0, 32.0]])
    tris = np.array([[0, 1, 2], [3, 4, 5]])
    depth = np.array([5.0, 5, 5, 2, 2, 2])
    r = rasterize(pts, tris, 32, 32, depth=depth)
    assert set(np.unique(r.triangle[r.mask])) == {1}
    np.testing.assert_allclose(r.depth[r.mask], 2.0)
    assert np.isinf(r.depth[~r.mask]).all()


def test_shared_edge_has_no_cracks_and_no_overlap():
    pts = np.array([[0, 0], [40, 0], [40, 40], [0, 40.0]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    r = rasterize(pts, tris, 40, 40)
    assert r.mask.all()
    assert coverage_count(pts, tris, 40, 40).max() == 1


def test_overlap_is_counted_and_degenerate_or_empty_input_draws_nothing():
    pts = np.array([[0, 0], [20, 0], [0, 20.0]])
    assert coverage_count(pts, np.array([[0, 1, 2], [0, 1, 2]]), 20, 20).max() == 2
    flat = np.array([[0, 0], [10, 10], [20, 20.0]])
    assert not rasterize(flat, np.array([[0, 1, 2]]), 32, 32).mask.any()
    assert not rasterize(pts, np.zeros((0, 3), int), 8, 8).mask.any()
    outside = np.array([[-50, -50], [-40, -50], [-50, -40.0]])
    assert not rasterize(outside, np.array([[0, 1, 2]]), 16, 16).mask.any()
