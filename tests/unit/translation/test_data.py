import numpy as np

from magicmirror.translation.data import (
    DataConfig,
    Style,
    exaggerate,
    generate,
    region_weights,
    sample_expressions,
    umbrella_laplacian,
)

SMALL = DataConfig(regular_identities=4, regular_expressions=6, caricature_base=20, caricature_expr_identities=5,
                   caricature_expressions=4, test_identities=2, test_expressions=3, seed=3)


def test_generate_is_seeded_and_sized(tiny_model):
    a, b = generate(tiny_model, SMALL), generate(tiny_model, SMALL)
    np.testing.assert_array_equal(a.caricature.vertices, b.caricature.vertices)  # bit-exact: same seed, same process
    assert a.regular.vertices.shape == (24, tiny_model.n_vertices, 3)
    assert len(a.caricature) == 20 and len(a.caricature_expr) == 20 and len(a.regular_test) == 6
    assert set(a.regular.identity) == set(range(4))
    c = generate(tiny_model, DataConfig(**{**SMALL.__dict__, "seed": 4}))
    assert not np.allclose(a.regular.vertices, c.regular.vertices)


def test_caricatures_deviate_more_from_the_mean(tiny_model):
    d = generate(tiny_model, SMALL)

    def rms(v):
        return np.sqrt(((v - tiny_model.neutral) ** 2).sum(-1).mean(-1)).mean()
    assert rms(d.caricature.vertices) > 1.5 * rms(d.regular.vertices)


def test_exaggerate_identity_cases(tiny_model):
    names, regions = region_weights(tiny_model)
    lap = umbrella_laplacian(tiny_model.n_vertices, tiny_model.triangles)
    mean = tiny_model.neutral.astype(np.float64)
    shape = mean + tiny_model.identity_modes[0]
    plain = Style(1.0, np.zeros(len(names)), np.ones(3), 0.0)
    np.testing.assert_allclose(exaggerate(mean, shape, regions, lap, plain), shape, atol=1e-5)
    double = Style(2.0, np.zeros(len(names)), np.ones(3), 0.0)
    np.testing.assert_allclose(exaggerate(mean, shape, regions, lap, double) - mean, 2 * (shape - mean), atol=1e-5)
    np.testing.assert_allclose(exaggerate(mean, mean, regions, lap, Style(2.0, np.ones(len(names)), np.ones(3), 1.5)),
                               mean, atol=1e-5)


def test_expressions_are_sparse_and_bounded():
    from magicmirror.facemodel.arkit import NAMES
    w = sample_expressions(NAMES, 200, np.random.default_rng(0))
    assert np.all(w[0] == 0) and np.all((w >= 0) & (w <= 1))
    active = (w[1:] > 0).sum(1)
    assert active.min() >= 1 and active.max() <= 7
    jaw, close = NAMES.index("jawOpen"), NAMES.index("mouthClose")
    assert np.all(w[:, jaw] >= w[:, close])


def test_identity_sampling_covers_real_reconstructions():
    from magicmirror.translation.data import identity_coefficients
    c = identity_coefficients(4000, 40, np.random.default_rng(0))
    rms, peak = np.sqrt((c**2).mean(1)), np.abs(c).max(1)
    # builtin avatars reconstructed from photos: coefficient rms ~1.6-2, largest |c| ~5-7
    assert np.mean(rms > 2.0) > 0.15 and np.mean(peak > 7.0) > 0.05
    # the pack's prior stays the most common case
    assert 0.3 < np.mean(rms < 1.2) < 0.6 and np.median(rms) < 1.6
    narrow = identity_coefficients(4000, 40, np.random.default_rng(0), wide=0.0)
    assert abs(np.sqrt((narrow**2).mean()) - 1.0) < 0.02 and np.abs(narrow).max() < 6


def test_generated_identities_are_wider_than_the_prior(tiny_model):
    wide = generate(tiny_model, SMALL).caricature
    narrow = generate(tiny_model, DataConfig(**{**SMALL.__dict__, "identity_wide": 0.0})).caricature

    def spread(v):
        return np.abs(v - tiny_model.neutral).max()
    assert spread(wide.vertices) > 1.3 * spread(narrow.vertices)


def test_fold_free_caricature_backs_off_only_as_needed(tiny_model):
    from magicmirror.translation.data import fold_free_caricature
    from magicmirror.translation.metrics import flipped
    names, regions = region_weights(tiny_model)
    lap = umbrella_laplacian(tiny_model.n_vertices, tiny_model.triangles)
    mean = tiny_model.neutral.astype(np.float64)
    shape = mean + 2 * tiny_model.identity_modes[0]
    tri = tiny_model.triangles
    wild = Style(2.0, np.ones(len(names)), np.array([1.0, 1.0, 1.0]), 8.0)
    assert flipped(shape, exaggerate(mean, shape, regions, lap, wild), tri).any()
    safe = fold_free_caricature(mean, shape, regions, lap, wild, tri)
    assert not flipped(shape, safe, tri).any()
    assert np.abs(safe - mean).max() > 1.5 * np.abs(shape - mean).max()  # still a caricature
    mild = Style(1.5, np.zeros(len(names)), np.ones(3), 0.2)
    assert not flipped(shape, exaggerate(mean, shape, regions, lap, mild), tri).any()
    # bit-exact: with nothing folded the first trial, exaggerate's own output, is returned
    np.testing.assert_array_equal(fold_free_caricature(mean, shape, regions, lap, mild, tri),
                                  exaggerate(mean, shape, regions, lap, mild))


def test_compiled_fold_check_agrees_with_flipped(tiny_model):
    """The data generator's any_folded says what metrics.flipped(...).any() says, folds or none."""
    from magicmirror.translation._guard import any_folded
    from magicmirror.translation.metrics import flipped
    names, regions = region_weights(tiny_model)
    lap = umbrella_laplacian(tiny_model.n_vertices, tiny_model.triangles)
    mean = tiny_model.neutral.astype(np.float64)
    tri = np.ascontiguousarray(tiny_model.triangles, np.int32)
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(40):
        shape = mean + rng.normal(0, 1.5) * tiny_model.identity_modes[0]
        style = Style(rng.uniform(1, 2.5), rng.uniform(0, 2, len(names)), rng.uniform(0.7, 1.3, 3),
                      rng.uniform(0, 10))
        y = exaggerate(mean, shape, regions, lap, style).astype(np.float64)
        expected = bool(flipped(shape, y, tri).any())
        assert any_folded(np.ascontiguousarray(shape), np.ascontiguousarray(y), tri) == expected
        seen.add(expected)
    assert seen == {True, False}  # both outcomes were tested
