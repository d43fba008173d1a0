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
from magicmirror.translation.smoothing import MAX_EDGE_RATIO, MeshGuard, edge_limit, failing_vertices, fold_limit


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


def _fold_quadratics(x: np.ndarray, y: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each triangle's q(s) = a + b s + c s²: its normal on x + s (y − x) dotted with its normal on x."""
    x, d = np.asarray(x, np.float64)[triangles], (np.asarray(y, np.float64) - x)[triangles]
    e1, e2, f1, f2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], d[:, 1] - d[:, 0], d[:, 2] - d[:, 0]
    n0 = np.cross(e1, e2)
    return (n0 * n0).sum(1), ((np.cross(e1, f2) + np.cross(f1, e2)) * n0).sum(1), (np.cross(f1, f2) * n0).sum(1)


def _reference_fold_limit(x: np.ndarray, y: np.ndarray, triangles: np.ndarray, start: float) -> float:
    """fold_limit in numpy, every triangle's roots at once (the compiled loop's reference)."""
    a, b, c = _fold_quadratics(x, y, triangles)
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


def _expressive_frames(builtin, people, seed: int):
    """(x, y) per person: a random sparse expression, and it pushed through a doubled deviation with
    noise (some paths fold, some overstretch, some stay clean)."""
    rng = np.random.default_rng(seed)
    k = len(builtin.expression_modes)
    for b in people:
        x = b + np.tensordot(rng.uniform(0.0, 1.0, k) * (rng.random(k) < 0.1), builtin.expression_modes,
                             1).astype(np.float32)
        yield x, x + 2.0 * (b - builtin.neutral) + rng.normal(0.0, 0.05, x.shape).astype(np.float32)


def test_compiled_clean_test_agrees_with_the_limits_on_expressive_frames(builtin, people):
    """is_clean (compiled, the per-frame test) says clean exactly where the solved limits
    (fold_limit, edge_limit: per triangle and edge roots) lie beyond the strength, on frames with
    expressions pushed through a doubled deviation (some fold, some overstretch, some stay clean)."""
    edges = edges_from_triangles(builtin.triangles)
    guard = MeshGuard(builtin.triangles, edges, builtin.n_vertices)
    verdicts = []
    for x, y in _expressive_frames(builtin, people, seed=3):
        limit = min(fold_limit(x, y, builtin.triangles), edge_limit(x, y, edges, 3.0))
        for s in (0.25, 0.5, 1.0, 1.5, 2.0):
            if abs(limit - s) > 1e-6:
                assert guard.is_clean(x, y, s) == (limit > s), (limit, s)
                verdicts.append(limit > s)
    assert 0 < sum(verdicts) < len(verdicts)  # both verdicts were exercised
    degenerate = builtin.triangles.copy()
    degenerate[0, 2] = degenerate[0, 1]  # a triangle with no orientation on x cannot fold
    assert MeshGuard(degenerate, edges, builtin.n_vertices).is_clean(builtin.neutral, builtin.neutral, 1.0)


def _reference_failing(x: np.ndarray, y: np.ndarray, s: float, triangles: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """failing_vertices in numpy, every element at once (the compiled loop's reference)."""
    x, d = np.asarray(x, np.float64), np.asarray(y, np.float64) - x
    e = x[edges[:, 1]] - x[edges[:, 0]]
    g = e + s * (d[edges[:, 1]] - d[edges[:, 0]])
    long_edges = (g * g).sum(1) > MAX_EDGE_RATIO**2 * (e * e).sum(1)
    a, b, c = _fold_quadratics(x, y, triangles)
    vertex = (c > 0) & (-b > 0) & (-b < 2 * c * s) & (4 * a * c - b * b <= 0)
    folds = (a > 0) & ((a + s * (b + s * c) <= 0) | vertex)
    out = np.zeros(len(x), bool)
    out[edges[long_edges].ravel()] = True
    out[triangles[folds].ravel()] = True
    return out


def test_failing_vertices_marks_the_elements_the_clean_test_rejects(builtin, people):
    edges = edges_from_triangles(builtin.triangles)
    guard = MeshGuard(builtin.triangles, edges, builtin.n_vertices)
    counts = []
    for x, y in _expressive_frames(builtin, people, seed=4):
        for s in (0.5, 1.0, 2.0):
            got = failing_vertices(x, y, s, builtin.triangles, edges)
            np.testing.assert_array_equal(got, _reference_failing(x, y, s, builtin.triangles, edges))
            assert got.any() != guard.is_clean(x, y, s)
            counts.append(int(got.sum()))
    assert min(counts) == 0 < max(counts)  # clean and failing paths both met


def test_expression_safe_identity_change_is_clean_on_every_probe_and_local(builtin, people):
    """The session's identity change gives way where a full expression (a probe) would fold it,
    and only there: every probe then takes it cleanly, and far from the cut it is untouched."""
    edges = edges_from_triangles(builtin.triangles)
    guard = MeshGuard(builtin.triangles, edges, builtin.n_vertices)
    probes = st.expression_probes(builtin.expression_modes, builtin.expression_names).astype(np.float32)
    assert len(probes) > len(builtin.expression_modes)  # the left/right pairs too
    op = st.operators_from_arrays(st.model_style_arrays(builtin))["classic"]
    gave_way = 0
    for b in people:
        styled, _ = st.safe_caricature(op, b, builtin.triangles, edges)
        failing_before = sum(not guard.is_clean(b + p, styled + p, 1.0) for p in probes)
        safe, cut = st.expression_safe(b, styled, probes, builtin.triangles, edges)
        after = [guard.is_clean(b + p, safe + p, 1.0) for p in probes]
        assert all(after) or sum(not a for a in after) < failing_before
        if failing_before == 0:
            assert not cut.any() and np.array_equal(safe, styled)
            continue
        gave_way += 1
        near = np.linalg.norm(b[:, None] - b[cut][None], axis=2).min(1) <= 3.0 * st.GIVE_WAY_CM
        np.testing.assert_array_equal(safe[~near], styled[~near])  # local: the rest keeps its style
        assert (np.linalg.norm(safe - b, axis=1) <= np.linalg.norm(styled - b, axis=1) + 1e-5).all()  # only gives way
    assert gave_way > 0


def test_only_a_fine_mesh_ships_expression_probes(builtin):
    from magicmirror.translation.synthetic import synthetic_face_model

    assert "expression_probes" not in st.model_style_arrays(builtin)
    model = synthetic_face_model(subdivisions=4, n_identity=6, n_expression=2, seed=2)
    probes = st.model_style_arrays(model)["expression_probes"]
    assert probes.shape[1:] == model.neutral.shape and probes.dtype == np.float16


def test_translator_gives_way_on_the_probes_its_weights_ship(builtin, people, tmp_path):
    """A weights folder whose styles.npz has expression_probes (a fine mesh's) serves the
    session's styled face made expression-safe; without them, the plain safe caricature."""
    import shutil

    weights = tmp_path / "builtin"
    shutil.copytree(PACKAGED / "builtin", weights)
    probes = st.expression_probes(builtin.expression_modes, builtin.expression_names)
    with np.load(weights / STYLES_FILE) as z:
        arrays = {k: z[k] for k in z.files}
    np.savez(weights / STYLES_FILE, **arrays, expression_probes=probes)
    edges = edges_from_triangles(builtin.triangles)
    classic = st.operators_from_arrays(arrays)["classic"]

    def styled_and_safe(b):
        styled, _ = st.safe_caricature(classic, b, builtin.triangles, edges)
        return styled, *st.expression_safe(b, styled, probes.astype(np.float32), builtin.triangles, edges)

    b0 = next(b for b in people if styled_and_safe(b)[2].any())  # a face some probe folds
    styled, safe, _ = styled_and_safe(b0)
    with_probes = Translator.create("builtin", weights, neutral=b0)
    plain = Translator.create("builtin", neutral=b0)
    np.testing.assert_allclose(with_probes.translate_batch(b0[None], 1.0)[0], safe, atol=1e-4)
    np.testing.assert_allclose(plain.translate_batch(b0[None], 1.0)[0], styled, atol=1e-4)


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


def test_a_frame_whose_styled_identity_folds_keeps_a_clean_share_of_it(builtin):
    """Where the identity change c itself folds under a frame's expression x, the frame takes the
    share k of c that stays clean, and a clean part β of the network's expression change E on that:
    out = x + k c + β E, not the whole caricature scaled down towards the regular face."""
    test = regular_test_set(builtin, DataConfig())
    edges = edges_from_triangles(builtin.triangles)
    guard = MeshGuard(builtin.triangles, edges, builtin.n_vertices)
    t = Translator.create("builtin", shape_style="classic")
    neutral = ~np.any(test.expression > 0, axis=1)
    betas = []
    for pid in np.unique(test.identity):
        rows = np.flatnonzero(test.identity == pid)
        t.set_neutral(test.vertices[rows[neutral[rows]][0]])
        c = t._identity_change.astype(np.float64)
        for x in test.vertices[rows]:
            if guard.is_clean(x, x + c, 1.0):
                continue
            code, residual = t._encode(x[None])
            network = (t.decode(t._anchored(code)) + residual)[0] + t._offset  # the styled frame at strength 1
            if guard.is_clean(x, network, 1.0):
                continue  # the styled frame is clean as it is
            e = network - x - c
            out = t.translate_batch(x[None], 1.0)[0].astype(np.float64)
            assert guard.is_clean(x, out, 1.0)
            rest = out - x - guard.kept_strength(x, x + c, 1.0) * c
            beta = float((rest * e).sum() / (e * e).sum())
            np.testing.assert_allclose(rest, beta * e, atol=1e-3)
            betas.append(beta)
    assert betas and all(-1e-6 <= b <= 1.0 + 1e-6 for b in betas) and max(betas) > 0.5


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
