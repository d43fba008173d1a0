import numpy as np

from magicmirror.translation.hierarchy import (
    build_hierarchy,
    edges_from_triangles,
    scaled_laplacian,
)


def _dense(op, n_in):
    m = np.zeros((op.index.shape[0], n_in))
    for r in range(op.index.shape[0]):
        for i, w in zip(op.index[r], op.weight[r], strict=True):
            m[r, i] += w
    return m


def test_scaled_laplacian_matches_normalized_adjacency(tiny_model):
    n = tiny_model.n_vertices
    e = edges_from_triangles(tiny_model.triangles)
    a = np.zeros((n, n))
    a[e[:, 0], e[:, 1]] = a[e[:, 1], e[:, 0]] = 1
    d = a.sum(1)
    ref = -a / np.sqrt(np.outer(d, d))
    np.testing.assert_allclose(_dense(scaled_laplacian(n, e), n), ref, atol=1e-6)
    # D^½·1 is the eigenvector of −D^-½AD^-½ with eigenvalue −1: the spectrum lies in [−1, 1].
    op = scaled_laplacian(n, e)
    v = np.sqrt(d)[:, None]
    np.testing.assert_allclose(op.apply(v), -v, atol=1e-5)


def test_pooling_levels_shrink_and_preserve_constants(tiny_model):
    h = build_hierarchy(tiny_model.neutral, tiny_model.triangles)
    assert h.sizes[0] == tiny_model.n_vertices
    assert all(b < a for a, b in zip(h.sizes, h.sizes[1:], strict=False)) and h.sizes[-1] <= 12
    ones = np.ones((h.sizes[0], 2))
    for lvl, (down, up) in enumerate(zip(h.down, h.up, strict=True)):
        np.testing.assert_allclose(down.weight.sum(1), 1, atol=1e-6)
        np.testing.assert_allclose(up.weight.sum(1), 1, atol=1e-5)
        assert down.index.max() < h.sizes[lvl] and up.index.max() < h.sizes[lvl + 1]
        ones = down.apply(ones)
        np.testing.assert_allclose(ones, 1, atol=1e-5)
    # Down-sampling a smooth field then up-sampling it roughly recovers it.
    f = tiny_model.neutral[:, :1].astype(np.float64)
    back = h.up[0].apply(h.down[0].apply(f))
    assert np.abs(back - f).mean() < 0.5 * np.abs(f - f.mean()).mean()


def _three_pooling_levels():
    from magicmirror.translation.synthetic import synthetic_face_model

    model = synthetic_face_model(subdivisions=3, n_identity=2, n_expression=2, seed=1)
    h = build_hierarchy(model.neutral, model.triangles)
    assert len(h.down) == 3
    return h


def test_composed_operators_equal_the_levels_applied_in_turn():
    h = _three_pooling_levels()
    f = np.random.default_rng(0).normal(size=(h.sizes[0], 3))
    down, level = f, 2
    for lvl in range(level):
        down = h.down[lvl].apply(down)
    np.testing.assert_allclose(h.down_to(level).apply(f), down, atol=1e-5)
    up = down
    for lvl in reversed(range(level)):
        up = h.up[lvl].apply(up)
    np.testing.assert_allclose(h.up_from(level).apply(down), up, atol=1e-5)
    sub = h.from_level(level)
    assert sub.sizes == h.sizes[level:] and sub.laplacians[0] is h.laplacians[level]


def test_proxy_level_is_the_first_level_small_enough():
    h = _three_pooling_levels()
    assert h.proxy_level(h.sizes[0]) == 0
    assert h.proxy_level(h.sizes[0] - 1) == 1
    assert h.proxy_level(h.sizes[2]) == 2
    assert h.proxy_level(1) == len(h.sizes) - 2  # never the last level: a pooling must remain
