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


def _reference_rasterize(points, triangles, width, height, depth=None, eps=1e-5):
    """The earlier vectorized numpy rasterizer, pixel by pixel of every bounding box: the same
    float32 arithmetic the compiled loop must reproduce exactly."""
    points = np.asarray(points, np.float64)
    corners = points[triangles]
    tri_img = np.full(height * width, -1, np.int32)
    bary_img = np.zeros((height * width, 3), np.float32)
    z_img = np.full(height * width, np.inf, np.float32)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1 = b - a, c - a
    det = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    inv = np.where(np.abs(det) > 1e-12, 1.0 / np.where(det == 0, 1.0, det), 0.0)
    beta = np.stack([v1[:, 1], -v1[:, 0], -a[:, 0] * v1[:, 1] + v1[:, 0] * a[:, 1]], axis=1) * inv[:, None]
    gamma = np.stack([-v0[:, 1], v0[:, 0], a[:, 0] * v0[:, 1] - v0[:, 0] * a[:, 1]], axis=1) * inv[:, None]
    beta[inv == 0, 2] = -1.0
    coef = np.stack([beta, gamma], axis=1).astype(np.float32)
    lo = np.maximum(np.floor(corners.min(axis=1) - 0.5).astype(np.int64) + 1, 0)
    hi = np.minimum(np.floor(corners.max(axis=1) - 0.5).astype(np.int64), [width - 1, height - 1])
    for t in range(len(triangles)):
        if (hi[t] < lo[t]).any():
            continue
        ys, xs = np.mgrid[lo[t, 1]:hi[t, 1] + 1, lo[t, 0]:hi[t, 0] + 1]
        qx, qy = xs.ravel().astype(np.float32) + np.float32(0.5), ys.ravel().astype(np.float32) + np.float32(0.5)
        be = coef[t, 0, 0] * qx + coef[t, 0, 1] * qy + coef[t, 0, 2]
        ga = coef[t, 1, 0] * qx + coef[t, 1, 1] * qy + coef[t, 1, 2]
        bary = np.stack([1.0 - be - ga, be, ga], axis=1)
        inside = (bary >= -eps).all(axis=1)
        pix, bary = (ys.ravel() * width + xs.ravel())[inside], bary[inside]
        if depth is not None:
            z = (np.asarray(depth, np.float64)[triangles[t]] * bary.astype(np.float64)).sum(axis=1).astype(np.float32)
            win = z <= z_img[pix]
            pix, bary = pix[win], bary[win]
            z_img[pix] = z[win]
        tri_img[pix] = t
        bary_img[pix] = bary
    return tri_img.reshape(height, width), bary_img.reshape(height, width, 3), z_img.reshape(height, width)


def test_compiled_raster_matches_the_numpy_reference_bit_for_bit():
    rng = np.random.default_rng(3)
    for _ in range(6):
        f = int(rng.integers(1, 120))
        w, h = (int(s) for s in rng.integers(8, 90, size=2))
        corners = rng.uniform(-10, max(w, h) + 10, size=(f, 1, 2)) + rng.normal(0, rng.uniform(1, 25), size=(f, 3, 2))
        pts, tris = corners.reshape(-1, 2), np.arange(3 * f).reshape(-1, 3)
        depth = np.round(rng.uniform(1, 4, size=len(pts)), 1)  # rounded: ties between triangles occur
        for d in (None, depth):
            for eps in (1e-5, 1e-3):
                r = rasterize(pts, tris, w, h, depth=d, eps=eps)
                tri, bary, z = _reference_rasterize(pts, tris, w, h, d, eps)
                np.testing.assert_array_equal(r.triangle, tri)
                np.testing.assert_array_equal(r.barycentric, bary)  # bit-exact: the same float32 operations
                if d is not None:
                    np.testing.assert_array_equal(r.depth, z)
