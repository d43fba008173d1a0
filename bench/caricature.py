"""Caricatures that read as this person, in every shape style (issue 16).

`python -m bench.caricature [--quick] [--face-model ict]` scores a pack's translation, as served (each
person's neutral face anchors the session; magicmirror.translation.serving), for every style of
magicmirror.translation.styles on the multiview fixture people (b0 reconstructed from their photos,
skipped without ../shared) plus 200 generated identities (the training data's identity law, a
stream of its own):
- identification: each caricature's nearest regular face among all the people, by cosine of the
  similarity-aligned deviation from the mean face, each set centred on its own mean over people
  (metrics.identification_ranks); rank-1 share, also per group, and uncentred (the issue's plain
  nearest neighbour: a style's common change stays in the descriptor); both must reach 95 %;
- distinctiveness: the caricature's deviation along the person's own over the regular's, and the
  common part (the mean change over people) over the mean change;
- styles differ: mean vertex distance between two styles' caricatures after similarity alignment;
- expression transfer: Θ and ΔΘ correlations on held-out generated identities × expressions (as
  bench.translation), with both baselines at the style's exaggeration;
- clean: folded triangles and the longest edge over its regular length at strength 2, over the
  people's neutral faces and the expression set;
- time: the per-frame translation (wall and thread-CPU medians) for every style, and without a
  style (the trained mapping), interleaved in one run: ≤ 2 ms for the builtin pack, ≤ 5 ms for ICT.
Writes bench/results/caricature.json (builtin, the shipped weights) or caricature_ict.json (ICT, the
weights `magicmirror train --face-model ict` wrote into the cache; skipped with the reason without
them or without the pack).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from bench.common import RESULTS_DIR, write_result
from bench.translation import _identity_net, ours_and_baselines
from magicmirror.facemodel import load_face_model
from magicmirror.settings import get_settings
from magicmirror.translation.data import DataConfig, identity_coefficients, regular_test_set
from magicmirror.translation.hierarchy import edges_from_triangles
from magicmirror.translation.metrics import (
    distinctiveness,
    edge_ratio,
    flipped,
    identification_ranks,
    similarity_align,
)
from magicmirror.translation.serving import Translator, weights_dir_for
from magicmirror.translation.styles import STYLES, artist_statistics

MULTIVIEW = Path(os.environ.get("MM_SHARED", Path(__file__).resolve().parents[2] / "shared")) / \
    "fixtures" / "faces" / "multiview"
SUFFIXES = (".jpg", ".jpeg", ".png")
GENERATED_SEED = 16


def fixture_people(model) -> dict[str, np.ndarray]:
    """{folder: b0 (n, 3) cm} reconstructed (with the model's pack, no texture) from every multiview folder
    with at least two photos; folders the reconstruction refuses are left out with the reason."""
    from magicmirror.avatar.build import detect_landmarks
    from magicmirror.errors import InputError
    from magicmirror.media.images import read_image
    from magicmirror.perception import create_landmarker
    from magicmirror.reconstruction.static_modeling import reconstruct

    if not MULTIVIEW.is_dir():
        print(f"no fixture people: {MULTIVIEW} is absent")
        return {}
    landmarker = create_landmarker(get_settings().model_dir, threads=1)
    people = {}
    for folder in sorted({p.parent for p in MULTIVIEW.rglob("*") if p.suffix.lower() in SUFFIXES}):
        photos = sorted(p for p in folder.iterdir() if p.suffix.lower() in SUFFIXES)[:6]
        if len(photos) < 2:
            continue
        name = str(folder.relative_to(MULTIVIEW))
        try:
            images = [read_image(p) for p in photos]
            landmarks, _ = detect_landmarks(images, [p.name for p in photos], landmarker)
            people[name] = reconstruct(images, landmarks, [p.name for p in photos], model).b0
        except InputError as exc:
            print(f"fixture {name} left out: {exc}")
    return people


def generated_people(model, count: int) -> np.ndarray:
    """(count, n, 3) neutral faces drawn as the training identities are (DataConfig's law)."""
    c = DataConfig()
    coeffs = identity_coefficients(count, model.identity_modes.shape[0], np.random.default_rng(GENERATED_SEED),
                                   c.identity_wide, c.identity_max_scale)
    return (model.neutral + np.tensordot(coeffs, model.identity_modes, axes=1)).astype(np.float32)


def caricatures_of(translator: Translator, people: np.ndarray, strength: float) -> tuple[np.ndarray, np.ndarray]:
    """(p, n, 3) each person's neutral face translated in its own session; and (p,) style shares."""
    out, shares = [], []
    for b0 in people:
        translator.set_neutral(b0)
        out.append(translator.translate_batch(b0[None], strength)[0])
        shares.append(translator.style_share)
    translator.set_neutral(None)
    return np.stack(out), np.array(shares)


def clean_figures(translator: Translator, people: np.ndarray, test, model, edges: np.ndarray) -> dict:
    """Folds and edge ratios at strength 2 over the people's neutral faces and the expression set,
    and the neutral faces' exaggeration along their own deviation there (what the slider reaches)."""
    from bench.translation import translate_people

    neutral = caricatures_of(translator, people, 2.0)[0]
    expressive = translate_people(translator, test, 2.0)
    along = distinctiveness(people, neutral, model.neutral)["along_mean"]
    folds = np.concatenate([flipped(people, neutral, model.triangles).ravel(),
                            flipped(test.vertices, expressive, model.triangles).ravel()])
    ratio = max(
        float(edge_ratio(people, neutral, edges).max()), float(edge_ratio(test.vertices, expressive, edges).max())
    )
    return {"folded_triangles": int(folds.sum()), "folded_share": float(folds.mean()),
            "max_edge_ratio": ratio, "along_mean": along}


def frame_ms(translator: Translator, test, runs: int) -> tuple[float, float]:
    """Median wall and thread-CPU ms of one translate() call (encode, G, anchor, smooth, decode,
    style offset, clean test, strength): the CPU time is what the frame costs when other work
    shares the cores (the wall time then counts the waits too)."""
    translator.set_neutral(test.vertices[0])
    frames = np.resize(np.arange(min(len(test), 12)), runs + 10)
    times = np.empty((runs, 2))
    for i, k in enumerate(frames):
        wall, cpu = time.perf_counter(), time.thread_time()
        translator.translate(test.vertices[k])
        if i >= 10:  # the first calls warm the sessions up
            times[i - 10] = time.perf_counter() - wall, time.thread_time() - cpu
    return tuple(float(v) for v in np.median(times, axis=0) * 1e3)


def style_row(name: str, translator: Translator, people: np.ndarray, n_fixtures: int, test, model, ident,
              edges) -> tuple[dict, np.ndarray]:
    caric, shares = caricatures_of(translator, people, 1.0)
    rows, _ = ours_and_baselines(translator, model, test, ident)
    ours, edfm_row, land_row = rows
    ok, raw = (identification_ranks(people, caric, model.neutral, centred) for centred in (True, False))
    fixtures = slice(0, n_fixtures)  # the fixture people come first
    r = {"style": name, "identification_rank1": float(ok.mean()),
         "identification_rank1_fixtures": float(ok[fixtures].mean()) if n_fixtures else None,
         "identification_rank1_uncentred": float(raw.mean()),
         "identification_rank1_uncentred_fixtures": float(raw[fixtures].mean()) if n_fixtures else None,
         **distinctiveness(people, caric, model.neutral),
         "style_share_mean": float(shares.mean()), "style_share_min": float(shares.min()),
         "angle_correlation": ours["angle_correlation"],
         "expression_change_correlation": ours["expression_change_correlation"],
         "baseline_edfm_expression_change_correlation": edfm_row["expression_change_correlation"],
         "baseline_landmark_expression_change_correlation": land_row["expression_change_correlation"],
         "exaggeration": ours["exaggeration"], "identity_within_mean": ours["identity_within_mean"],
         "clean_at_strength_2": clean_figures(translator, people, test, model, edges)}
    print(
        f"{name:10s} rank-1 {r['identification_rank1']:.3f} (fixtures {r['identification_rank1_fixtures']}, "
        f"uncentred {r['identification_rank1_uncentred']:.3f} / {r['identification_rank1_uncentred_fixtures']}) "
        f"along {r['along_mean']:.2f} (median "
        f"{r['along_median']:.2f}) common {r['common_share']:.2f} share kept {r['style_share_mean']:.2f} | "
        f"Θ {r['angle_correlation']:.3f} ΔΘ {r['expression_change_correlation']:.3f} vs "
        f"{r['baseline_edfm_expression_change_correlation']:.3f} / "
        f"{r['baseline_landmark_expression_change_correlation']:.3f} | s=2 folds "
        f"{r['clean_at_strength_2']['folded_triangles']} edge {r['clean_at_strength_2']['max_edge_ratio']:.2f} "
        f"along {r['clean_at_strength_2']['along_mean']:.2f}"
    )
    return r, caric


def artist_agreement(regular: np.ndarray, caricature: np.ndarray, model) -> dict:
    """The caricatures' frontal measures as bench.caricature_statistics takes them from drawings
    (landmarks similarity-aligned in 2D to the mean face, 13 log length ratios): per measure the
    common shift and the spread ratio over the regular faces', next to the artists' (caricatures
    proper), and the correlation of the two sets of common shifts."""
    from bench.caricature_statistics import MEASURES, frontal_mean_landmarks, measure, procrustes_2d

    mean_lm = frontal_mean_landmarks()
    ref = measure(mean_lm)

    def log_ratios(shapes: np.ndarray) -> np.ndarray:
        lm = model.landmark_vertices(shapes.astype(np.float64))
        return np.stack([np.log(measure(procrustes_2d(np.c_[v[:, 0], -v[:, 1]], mean_lm)) / ref) for v in lm])
    lr, lc = log_ratios(regular), log_ratios(caricature)
    artists = artist_statistics()["statistics"]["caricatures"]
    rows = {name: {"common": float(lc[:, i].mean() - lr[:, i].mean()),
                   "spread": float(lc[:, i].std() / max(lr[:, i].std(), 1e-9)),
                   "artists_common": artists[name]["common"], "artists_spread": artists[name]["spread"]}
            for i, (name, _, _, _) in enumerate(MEASURES)}
    ours = np.array([r["common"] for r in rows.values()])
    theirs = np.array([r["artists_common"] for r in rows.values()])
    return {"measures": rows, "common_correlation": float(np.corrcoef(ours, theirs)[0, 1]),
            "median_spread": float(np.median([r["spread"] for r in rows.values()]))}


def style_distances(caricatures: dict[str, np.ndarray]) -> dict[str, float]:
    """{"a vs b": mean over people of the mean vertex distance (cm) of a's caricature aligned onto b's}."""
    names = list(caricatures)
    return {f"{a} vs {b}": float(np.mean([np.linalg.norm(similarity_align(x[None], y)[0] - y, axis=1).mean()
                                          for x, y in zip(caricatures[a], caricatures[b], strict=True)]))
            for i, a in enumerate(names) for b in names[i + 1:]}


def acceptance(rows: list[dict], distances: dict[str, float], trained_ms: float, budget_ms: float,
               budget_key: str) -> dict[str, bool]:
    ok = {"identification_rank1_ge_0_95": all(r["identification_rank1"] >= 0.95 for r in rows),
          "identification_rank1_fixtures_ge_0_95": all(r["identification_rank1_fixtures"] is None or
                                                       r["identification_rank1_fixtures"] >= 0.95 for r in rows),
          "identification_rank1_uncentred_ge_0_95": all(
              r["identification_rank1_uncentred"] >= 0.95 and (r["identification_rank1_uncentred_fixtures"] is None or
                                                                r["identification_rank1_uncentred_fixtures"] >= 0.95)
              for r in rows),
          "along_own_deviation_ge_1_5": all(r["along_mean"] >= 1.5 for r in rows),
          "common_share_le_0_5": all(r["common_share"] <= 0.5 for r in rows),
          "styles_differ_ge_0_3_cm": min(distances.values()) >= 0.3,
          "theta_ge_0_9": all(r["angle_correlation"] >= 0.9 for r in rows),
          "expression_change_beats_baselines": all(
              r["expression_change_correlation"] > max(r["baseline_edfm_expression_change_correlation"],
                                                       r["baseline_landmark_expression_change_correlation"])
              for r in rows),
          "no_folds_at_strength_2": all(r["clean_at_strength_2"]["folded_triangles"] == 0 for r in rows),
          "edges_le_3x_at_strength_2": all(r["clean_at_strength_2"]["max_edge_ratio"] <= 3.0 for r in rows),
          budget_key: all(r["translate_ms"] <= budget_ms for r in rows)}
    print("acceptance:", ok, f"(trained mapping alone {trained_ms:.2f} ms)")
    return ok


def timings(model, weights: Path, runs: int) -> tuple[dict[str, tuple[float, float]], tuple[float, float]]:
    """({style: (wall, CPU) ms per frame}, the trained mapping's), interleaved so the load hits all
    alike."""
    test = regular_test_set(model, DataConfig())
    translators = {name: Translator.create(model.name, weights, shape_style=name) for name in STYLES}
    trained = Translator.create(model.name, weights)
    trained.shape_style = None  # the network's own caricature, for the time comparison
    rounds = {name: [] for name in [*STYLES, ""]}
    for _ in range(5):
        for name, t in [*translators.items(), ("", trained)]:
            rounds[name].append(frame_ms(t, test, runs // 5))
    med = {name: tuple(float(x) for x in np.median(v, axis=0)) for name, v in rounds.items()}
    return {name: med[name] for name in STYLES}, med[""]


def add_timings(result: dict, per_style: dict[str, tuple[float, float]], trained: tuple[float, float],
                load: float) -> None:
    """The per-frame times into the result's rows, with the styled / unstyled CPU ratio."""
    for row in result["styles"]:
        row["translate_ms"], row["translate_cpu_ms"] = per_style[row["style"]]
        row["translate_cpu_over_trained_mapping"] = row["translate_cpu_ms"] / trained[1]
    result["trained_mapping_translate_ms"], result["trained_mapping_translate_cpu_ms"] = trained
    result["load_average_1m_at_timing"] = load
    print(f"per frame (load {load:.1f}), wall / CPU ms:",
          {k: tuple(round(x, 3) for x in v) for k, v in per_style.items()},
          f"trained mapping {trained[0]:.3f} / {trained[1]:.3f} ms")


# per-frame budget of each pack's translation (issue 16), ms
BUDGET_MS = {"builtin": 2.0, "ict": 5.0}


def result_name(model) -> str:
    return "caricature" if model.name == "builtin" else f"caricature_{model.name}"


def retime(model, weights: Path, load: float) -> int:
    path = RESULTS_DIR / f"{result_name(model)}.json"
    result = json.loads(path.read_text())
    per_style, trained = timings(model, weights, 1000)
    add_timings(result, per_style, trained, load)
    result["acceptance"][budget_key(model)] = all(v[0] <= BUDGET_MS[model.name] for v in per_style.values())
    result.pop("machine", None)
    print(write_result(result_name(model), result))
    return 0


def budget_key(model) -> str:
    return f"translate_le_{BUDGET_MS[model.name]:g}_ms"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="40 generated people, no fixtures, fewer runs")
    parser.add_argument("--timing-only", action="store_true",
                        help="only re-time every style and the trained mapping into the existing JSON")
    parser.add_argument("--face-model", default="builtin", choices=sorted(BUDGET_MS),
                        help="ict: the weights trained into the cache by `magicmirror train --face-model ict`")
    args = parser.parse_args(argv)
    settings = get_settings()
    ict = settings.ict_files()
    if args.face_model == "ict" and not ict.present():
        print(f"skipped: no ICT pack at {ict.pack} nor ICT-FaceKit source at {ict.source}")
        return 0
    model = load_face_model(args.face_model, ict)
    weights = weights_dir_for(model.name, settings.cache_dir)
    if not (weights / "meta.json").is_file():
        print(f"skipped: no {model.name} translation weights at {weights} (run `magicmirror train "
              f"--face-model {model.name}`)")
        return 0
    load = os.getloadavg()[0]
    if args.timing_only:
        return retime(model, weights, load)
    fixtures = {} if args.quick else fixture_people(model)
    generated = generated_people(model, 40 if args.quick else 200)
    people = np.concatenate([np.stack(list(fixtures.values())), generated]) if fixtures else generated
    test = regular_test_set(model, DataConfig())
    ident = _identity_net(weights)
    edges = edges_from_triangles(model.triangles)
    runs = 100 if args.quick else 400
    rows, caricatures = [], {}
    t0 = time.perf_counter()
    for name in STYLES:
        row, caricatures[name] = style_row(name, Translator.create(model.name, weights, shape_style=name), people,
                                           len(fixtures), test, model, ident, edges)
        rows.append(row)
    per_style, trained = timings(model, weights, runs)
    timing_load = os.getloadavg()[0]
    distances = style_distances(caricatures)
    agreement = artist_agreement(people, caricatures["classic"], model)
    print(f"classic vs the artists: common-shift correlation {agreement['common_correlation']:.2f}, "
          f"median spread {agreement['median_spread']:.2f}×")
    print("style distances (cm):", {k: round(v, 3) for k, v in distances.items()})
    result = {"load_average_1m_at_start": load, "people": {"fixtures": sorted(fixtures), "generated": len(generated),
                                                           "generated_seed": GENERATED_SEED},
              "expression_set": {"identities": int(test.identity.max() + 1), "shapes": len(test)},
              "styles": rows, "style_distances_cm": distances, "min_style_distance_cm": min(distances.values()),
              "classic_vs_artist_statistics": agreement,
              "seconds": time.perf_counter() - t0}
    add_timings(result, per_style, trained, timing_load)
    result["acceptance"] = acceptance(rows, distances, trained[0], BUDGET_MS[model.name], budget_key(model))
    if not args.quick:
        print(write_result(result_name(model), result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
