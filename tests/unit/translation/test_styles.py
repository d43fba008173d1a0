"""Shape styles (issue 16): the operators, their shipped arrays, serving with a style, cleanliness."""

import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.facemodel import load_builtin
from magicmirror.translation import styles as st
from magicmirror.translation.data import DataConfig, identity_coefficients, regular_test_set
from magicmirror.translation.hierarchy import edges_from_triangles
from magicmirror.translation.metrics import (
    distinctiveness,
    edge_ratio,
    flipped,
    identification_rank1,
    similarity_align,
)
from magicmirror.translation.serving import PACKAGED, STYLES_FILE, Translator
from magicmirror.translation.smoothing import MeshGuard, edge_limit, fold_limit


@pytest.fixture(scope="module")
def builtin():
    return load_builtin()


@pytest.fixture(scope="module")
def people(builtin):
    """(12, n, 3) neutral faces drawn as the training identities are, wide ones included."""
    c = identity_coefficients(12, builtin.identity_modes.shape[0], np.random.default_rng(5))
    return (builtin.neutral + np.tensordot(c, builtin.identity_modes, axes=1)).astype(np.float32)


def test_shipped_styles_are_the_ones_the_code_makes(builtin):
    """styles.npz is rebuilt by `magicmirror train --styles-only`; a style edit without it fails here."""
    with np.load(PACKAGED / "builtin" / STYLES_FILE) as z:
        shipped = {k: z[k] for k in z.files}
    fresh = st.model_style_arrays(builtin)
    assert sorted(shipped) == sorted(fresh)
    for k, v in fresh.items():
        np.testing.assert_allclose(shipped[k], v, atol=1e-5, err_msg=k)


def test_at_least_four_named_styles_and_unknown_names_refused():
    assert len(st.style_names()) >= 4 and st.DEFAULT_STYLE in st.style_names()
    with pytest.raises(InputError, match="classic"):
        st.get_style("cubist")
    summary = st.style_summary("classic")
    assert summary["default"] and summary["region_gains"]["cheeks"] > summary["region_gains"]["brows"]


def test_operator_is_linear_in_the_deviation_with_a_common_change(builtin, people):
    op = st.operators_from_arrays(st.model_style_arrays(builtin))["long_face"]
    np.testing.assert_allclose(op(builtin.neutral), builtin.neutral + op.common, atol=1e-5)
    np.testing.assert_allclose(op(people[0]) - op(people[1]), op.gain * (people[0] - people[1]), atol=1e-4)
    assert op.gain[:, 1].mean() > op.gain[:, 0].mean()  # long face: vertical deviations grow most
    # detail outside the identity modes (what a reconstruction adds) is kept, not exaggerated
    basis = builtin.identity_modes.reshape(len(builtin.identity_modes), -1).T.astype(np.float64)
    detail = np.random.default_rng(2).normal(0.0, 0.05, basis.shape[0])
    detail -= basis @ np.linalg.lstsq(basis, detail, rcond=None)[0]
    detailed = people[0] + detail.reshape(-1, 3).astype(np.float32)
    np.testing.assert_allclose(op(detailed) - op(people[0]), detailed - people[0], atol=1e-4)


def test_common_change_meets_its_measured_targets(builtin):
    stats = st.artist_statistics()
    targets = st.common_targets(st.get_style("big_head"), stats)
    lm = lambda v: builtin.landmark_vertices(np.asarray(v, np.float64))  # noqa: E731
    change = st.common_change(builtin.neutral.astype(np.float64), lm, targets, stats)
    measures = [stats["statistics"]["caricatures"][k] for k in targets]
    got = np.log(st.measure_lengths(lm(builtin.neutral + change), measures)
                 / st.measure_lengths(lm(builtin.neutral), measures))
    np.testing.assert_allclose(got, list(targets.values()), atol=0.01)


def test_safe_caricature_is_clean_at_strength_one(builtin, people):
    edges = edges_from_triangles(builtin.triangles)
    op = st.operators_from_arrays(st.model_style_arrays(builtin))["classic"]
    shares = []
    for b in people:
        c, share = st.safe_caricature(op, b, builtin.triangles, edges)
        shares.append(share)
        assert not flipped(b, c, builtin.triangles).any()
        assert edge_ratio(b, c, edges).max() <= 3.0
        np.testing.assert_allclose(c, b + share * (op(b) - b), atol=1e-4)
    assert max(shares) == 1.0 and 0.0 < min(shares)


def _reference_fold_limit(x: np.ndarray, y: np.ndarray, triangles: np.ndarray, start: float) -> float:
    """fold_limit in numpy, every triangle's roots at once (the compiled loop's reference)."""
    x, d = np.asarray(x, np.float64)[triangles], (np.asarray(y, np.float64) - x)[triangles]
    e1, e2, f1, f2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], d[:, 1] - d[:, 0], d[:, 2] - d[:, 0]
    n0 = np.cross(e1, e2)
    a, b, c = (n0 * n0).sum(1), ((np.cross(e1, f2) + np.cross(f1, e2)) * n0).sum(1), (np.cross(f1, f2) * n0).sum(1)
    disc = b * b - 4 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        roots = np.stack([-a / b, (-b - root) / (2 * c), (-b + root) / (2 * c)])
    linear = np.abs(c) < 1e-12 * a
    valid = np.stack([linear & (b != 0), ~linear & (disc >= 0), ~linear & (disc >= 0)]) & (roots > start)
    unfolded = (a + b * start + c * start * start > 0) & (a > 0)
    return float(np.where(unfolded, np.where(valid, roots, np.inf).min(0), np.inf).min())


def test_mesh_guard_matches_the_reference_limits(builtin, people):
    edges = edges_from_triangles(builtin.triangles)
    guard = MeshGuard(builtin.triangles, edges, builtin.n_vertices)
    x, y = people[0], people[0] + 2.0 * (people[0] - builtin.neutral)
    for start in (0.0, 0.5):
        assert fold_limit(x, y, builtin.triangles, start) == pytest.approx(
            _reference_fold_limit(x, y, builtin.triangles, start), rel=1e-12)
    assert guard.fold_limit(x, y) == pytest.approx(fold_limit(x, y, builtin.triangles))
    s = edge_limit(x, y, edges, 3.0)
    assert guard.edge_limit(x, y) == pytest.approx(s)
    ratios = edge_ratio(x, x + s * (y - x), edges)
    assert ratios.max() == pytest.approx(3.0, abs=1e-6)  # the longest edge just reaches 3×
    limit = min(guard.fold_limit(x, y), s)
    assert guard.is_clean(x, y, 0.99 * limit) and not guard.is_clean(x, y, 1.01 * limit)
    assert guard.clean_strength(x, y, 0.5 * limit) == 0.5 * limit


def test_compiled_clean_test_agrees_with_the_limits_on_expressive_frames(builtin, people):
    """is_clean (compiled, the per-frame test) says clean exactly where the solved limits
    (fold_limit, edge_limit: per triangle and edge roots) lie beyond the strength, on frames with
    expressions pushed through a doubled deviation (some fold, some overstretch, some stay clean)."""
    edges = edges_from_triangles(builtin.triangles)
    guard = MeshGuard(builtin.triangles, edges, builtin.n_vertices)
    rng = np.random.default_rng(3)
    verdicts = []
    for b in people:
        x = b + np.tensordot(rng.uniform(0.0, 1.0, len(builtin.expression_modes)) * (rng.random(
            len(builtin.expression_modes)) < 0.1), builtin.expression_modes, 1).astype(np.float32)
        y = x + 2.0 * (b - builtin.neutral) + rng.normal(0.0, 0.05, x.shape).astype(np.float32)
        limit = min(fold_limit(x, y, builtin.triangles), edge_limit(x, y, edges, 3.0))
        for s in (0.25, 0.5, 1.0, 1.5, 2.0):
            if abs(limit - s) > 1e-6:
                assert guard.is_clean(x, y, s) == (limit > s), (limit, s)
                verdicts.append(limit > s)
    assert 0 < sum(verdicts) < len(verdicts)  # both verdicts were exercised
    degenerate = builtin.triangles.copy()
    degenerate[0, 2] = degenerate[0, 1]  # a triangle with no orientation on x cannot fold
    assert MeshGuard(degenerate, edges, builtin.n_vertices).is_clean(builtin.neutral, builtin.neutral, 1.0)


def test_translator_serves_every_style_clean_up_to_strength_two(builtin):
    test = regular_test_set(builtin, DataConfig(test_identities=3, test_expressions=6))
    edges = edges_from_triangles(builtin.triangles)
    outputs = {}
    for name in st.style_names():
        t = Translator.create("builtin", shape_style=name)
        for pid in range(3):
            rows = np.flatnonzero(test.identity == pid)
            b0 = test.vertices[rows[0]]
            t.set_neutral(b0)
            styled, _ = st.safe_caricature(t._styles[name], b0, builtin.triangles, edges)
            np.testing.assert_allclose(t.translate_batch(b0[None], 1.0)[0], styled, atol=1e-4)  # the style's face
            np.testing.assert_allclose(t.translate_batch(b0[None], 0.0)[0], b0, atol=1e-6)
            for s in (1.0, 2.0):
                out = t.translate_batch(test.vertices[rows], s)
                assert not flipped(test.vertices[rows], out, builtin.triangles).any()
                assert edge_ratio(test.vertices[rows], out, edges).max() <= 3.0 + 1e-4
        outputs[name] = t.translate_batch(b0[None], 1.0)[0]
    assert np.abs(outputs["long_face"] - outputs["wide_face"]).max() > 0.2  # cm: the styles differ


def test_style_changes_mid_session_and_bad_names(builtin):
    b0 = builtin.neutral
    t = Translator.create("builtin", neutral=b0)
    assert t.shape_style == st.DEFAULT_STYLE
    frame = b0 + 0.3 * builtin.expression_modes[builtin.expression_names.index("jawOpen")]
    classic = t.translate(frame)
    t.set_shape_style("big_head")
    assert np.abs(t.translate(frame) - classic).max() > 0.2
    with pytest.raises(InputError, match="must be one of"):
        t.set_shape_style("cubist")


def test_weights_without_styles_serve_the_trained_mapping(tiny_trained):
    _, data, weights = tiny_trained
    t = Translator.create("synthetic", weights, neutral=data.regular_test.vertices[0])
    assert t.shape_style is None
    with pytest.raises(InputError, match="styles-only|export-only"):
        t.set_shape_style("classic")


def test_metrics_on_exact_cases(builtin, people):
    mean = builtin.neutral
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    moved = 1.7 * people[:2] @ rot.T + np.array([3.0, -1.0, 2.0])
    np.testing.assert_allclose(similarity_align(moved, people[0])[0], people[0], atol=1e-4)
    doubled = mean + 2.0 * (people - mean)  # EDFM: every deviation doubled
    d = distinctiveness(people, doubled, mean)
    assert d["along_mean"] == pytest.approx(2.0) and d["share_along_ge_1_5"] == 1.0
    mirrored = np.concatenate([people, 2 * mean - people])  # deviations ±d: no change in common
    assert distinctiveness(mirrored, mean + 2.0 * (mirrored - mean), mean)["common_share"] < 1e-6
    same_for_all = people + np.array([0.0, 1.0, 0.0], np.float32)
    assert distinctiveness(people, same_for_all, mean)["common_share"] == pytest.approx(1.0)
    assert identification_rank1(people, doubled, mean) == 1.0
    assert identification_rank1(people, doubled[::-1], mean) < 0.2
    # a change every caricature shares is not identity: centred, it does not hide the person
    bulge = np.zeros_like(mean)
    bulge[:, 2] = 3.0 * np.exp(-((mean[:, :2] - mean[:, :2].mean(0)) ** 2).sum(1) / 8.0)
    assert identification_rank1(people, doubled + bulge, mean) == 1.0


def test_a_fine_mesh_gets_a_smoothed_style():
    """Above SMOOTHED_ABOVE_VERTICES the style's change is smoothed in space: detail finer than
    its σ (what folds a fine mesh's thin parts) is gone, the change's coarse part is kept."""
    from magicmirror.translation.synthetic import synthetic_face_model

    model = synthetic_face_model(subdivisions=4, n_identity=6, n_expression=2, seed=2)
    assert model.n_vertices > st.SMOOTHED_ABOVE_VERTICES
    arrays = st.model_style_arrays(model)
    assert float(arrays["smoothing_cm"]) == pytest.approx(st.STYLE_SMOOTHING_CM)
    smooth = st.operators_from_arrays(arrays)["classic"]
    raw = st.operators_from_arrays({k: v for k, v in arrays.items() if k != "smoothing_cm"})["classic"]
    assert raw.smoothing is None and np.allclose(smooth.smoothing.sum(1), 1.0)  # weights sum to one
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.05, model.neutral.shape)
    assert np.linalg.norm(smooth.smoothing @ noise) < 0.3 * np.linalg.norm(noise)
    b = (model.neutral + np.tensordot(rng.normal(0, 1.5, 6), model.identity_modes, 1)).astype(np.float32)
    change, raw_change = smooth(b) - b, raw(b) - b
    assert 0.5 * np.linalg.norm(raw_change) < np.linalg.norm(change) < np.linalg.norm(raw_change)
