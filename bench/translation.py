"""3D style translation quality and speed (issue 6): ours vs the 6.3 baselines, 6.2 ablations.

`python -m bench.translation [--weights DIR] [--quick]` evaluates on held-out generated identities
(DataConfig's regular_test stream: identities never seen in training) of the builtin pack:
- identity: cosine similarity of the caricature identity network's features (identity.onnx, trained
  on Y) within a person across expressions and across people;
- expression: Pearson correlation of the landmark-angle vector Θ of input and output (and the
  stricter correlation of the changes ΔΘ from each person's neutral face);
- exaggeration: mean RMS distance from the mean face, output over input, at strength 1;
- baselines (per-frame EDFM; 3D-landmark EDFM + Laplacian deformation) at our exaggeration;
- ablations with short trainings on the trained VAEs (no L_ang, no L_pair, shape-space CycleGAN)
  and a VAE-only L_exp ablation (Fig. 12: reconstruction with and without L_exp);
- ONNX vs PyTorch agreement, per-frame time (one thread), strength sweep plausibility.
`--face-model ict` scores instead a trained pack's weights from the cache (ours and both
baselines, time) -> translation_quality_ict.json. `--ict-timing` times instead the per-frame translation of the
ICT pack's architecture (9,409
vertices, five poolings) with untrained networks: the cost depends on the graphs' sizes, not on the
weights' values. It adds timing.ict_* to the existing JSON and skips, with the reason, without the pack.
"Ours" is scored exactly as served: each person's neutral face anchors the codes (a session's b0;
magicmirror.translation.anchoring); the paper's per-frame codes are an ablation row.
Writes bench/results/translation_quality.json.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort

from bench.common import RESULTS_DIR, median_ms, write_result
from magicmirror.facemodel import load_builtin
from magicmirror.settings import get_settings
from magicmirror.translation import landmarks as lmk
from magicmirror.translation.baselines import LandmarkLaplacianBaseline, edfm
from magicmirror.translation.data import DataConfig, generate
from magicmirror.translation.metrics import (
    angle_correlation,
    exaggeration_ratio,
    expression_change_correlation,
    flipped,
    identity_consistency,
)
from magicmirror.translation.serving import PACKAGED, Translator


def _identity_net(weights: Path) -> ort.InferenceSession:
    o = ort.SessionOptions()
    o.intra_op_num_threads = 1
    return ort.InferenceSession(str(weights / "identity.onnx"), o, providers=["CPUExecutionProvider"])


def score(name: str, inputs: np.ndarray, outputs: np.ndarray, model, test, ident) -> dict:
    """All quality metrics of one method's outputs (m, n, 3) for the test inputs (m, n, 3)."""
    p, e = test.identity.max() + 1, len(test) // (test.identity.max() + 1)
    feats = ident.run(None, {"vertices": outputs.astype(np.float32)})[0].reshape(p, e, -1)
    th_in = lmk.polygon_angles(model.landmark_vertices(inputs))
    th_out = lmk.polygon_angles(model.landmark_vertices(outputs))
    neutral = ~np.any(test.expression > 0, axis=1)
    flips = _flipped_fraction(inputs, outputs, model.triangles)
    r = {"method": name, **{f"identity_{k}": v for k, v in identity_consistency(feats).items()},
         "angle_correlation": angle_correlation(th_in, th_out),
         "expression_change_correlation": expression_change_correlation(th_in, th_out, test.identity, neutral),
         "exaggeration": exaggeration_ratio(inputs, outputs, model.neutral),
         "flipped_triangles": flips}
    print(f"{name:28s} id within {r['identity_within_mean']:.3f} across {r['identity_across_mean']:.3f} | "
          f"Θ corr {r['angle_correlation']:.3f} ΔΘ corr {r['expression_change_correlation']:.3f} | "
          f"exag {r['exaggeration']:.2f} | flips {flips:.4f}")
    return r


def ours_and_baselines(translator: Translator, model, test, ident) -> tuple[list[dict], LandmarkLaplacianBaseline]:
    """Scores of ours (anchored, as served) and of both 6.3 baselines at our exaggeration (at
    least 1.5×); and the 3D-landmark baseline, for timing."""
    x = test.vertices
    rows = [score("ours (VAE-CycleGAN)", x, translate_people(translator, test), model, test, ident)]
    gain = max(1.5, rows[0]["exaggeration"])
    rows.append(score("per-frame EDFM", x, edfm(x, model.neutral, gain), model, test, ident))
    idx, w = lmk.landmark_gather(model.triangles, model.landmark_triangles, model.landmark_barycentric,
                                 np.asarray(lmk.EXPRESSION_LANDMARKS))
    base3d = LandmarkLaplacianBaseline(model.neutral, model.triangles, idx, w, gain)
    rows.append(score("3D-landmark EDFM + Laplacian", x, np.stack([base3d(v) for v in x]), model, test, ident))
    return rows, base3d


def _flipped_fraction(a: np.ndarray, b: np.ndarray, tri: np.ndarray) -> float:
    return float(flipped(a, b, tri).mean())


def translate_people(translator: Translator, test, strength: float | None = None,
                     anchored: bool = True) -> np.ndarray:
    """Each test person's shapes translated as one session: anchored to that person's neutral shape
    (the session's b0) unless anchored=False. (m, n, 3) in test order."""
    out = np.empty_like(test.vertices)
    neutral = ~np.any(test.expression > 0, axis=1)
    for pid in np.unique(test.identity):
        rows = np.flatnonzero(test.identity == pid)
        translator.set_neutral(test.vertices[rows[neutral[rows]][0]] if anchored else None)
        out[rows] = translator.translate_batch(test.vertices[rows], strength)
    translator.set_neutral(None)
    return out


def _torch_rows(model, data, weights: Path, ckpt_path: Path, test, ident, quick: bool, ours_gain: float) -> dict:
    """ONNX-vs-PyTorch agreement and the ablations; needs torch and the training checkpoint."""
    import torch

    from magicmirror.translation.export import EncoderG
    from magicmirror.translation.training import (
        TrainConfig,
        train_cyclegan,
        train_shape_cyclegan,
        train_vae,
    )
    torch.set_num_threads(1)
    ck = torch.load(ckpt_path, weights_only=False)
    x = test.vertices
    with torch.no_grad():
        xt = torch.from_numpy(x)
        code, residual = EncoderG(ck["vae_x"], ck["g"])(xt)
        ref = (ck["vae_y"].decode(code) + residual).numpy()
    translator = Translator.create("builtin", weights)
    onnx_out = translator.translate_batch(x)
    out = {"onnx_vs_pytorch_max_abs_cm": float(np.abs(onnx_out - ref).max()),
           "onnx_vs_pytorch_shapes": int(len(x)), "ablations": []}
    epochs = 1  # short trainings (the shipped model has TrainConfig.gan_epochs); same budget for every row
    base = TrainConfig(gan_epochs=epochs, threads=1, progress=False)
    variants = [("ours, short CycleGAN", {}), ("no L_ang", {"use_ang": False}), ("no L_pair", {"use_pair": False})]
    for name, change in variants:
        cfg = TrainConfig(**{**base.__dict__, **change})
        t = time.perf_counter()
        g, _, _ = train_cyclegan(model, ck["vae_x"], ck["vae_y"], data.regular, data.caricature_expr, cfg)
        with torch.no_grad():
            y = ck["vae_y"].decode(g(ck["vae_x"].encode(torch.from_numpy(x))[0].clamp(-3, 3))).numpy()
        out["ablations"].append({**score(name, x, y, model, test, ident), "gan_epochs": epochs,
                                 "train_seconds": time.perf_counter() - t})
    t = time.perf_counter()
    gs, _ = train_shape_cyclegan(model, ck["vae_x"], ck["vae_y"], data.regular, data.caricature_expr, base)
    with torch.no_grad():
        y = gs(torch.from_numpy(x)).numpy()
    out["ablations"].append({**score("shape-space CycleGAN", x, y, model, test, ident), "gan_epochs": epochs,
                             "train_seconds": time.perf_counter() - t})
    out["vae_l_exp"] = _l_exp_ablation(model, data, test, quick, train_vae, TrainConfig)
    return out


def _l_exp_ablation(model, data, test, quick: bool, train_vae, TrainConfig) -> list[dict]:
    """Fig. 12: X-VAE reconstruction of held-out shapes with and without L_exp (same short schedule)."""
    import torch
    rows = []
    which = np.asarray(lmk.EXPRESSION_LANDMARKS)
    for use in (True, False):
        cfg = TrainConfig(threads=1, progress=False, use_exp=use)
        vae, _, _ = train_vae(model, data.regular.vertices, data.regular.identity, cfg.latent_x, 1, cfg, "x")
        with torch.no_grad():
            rec = vae(torch.from_numpy(test.vertices))[0].numpy()
        lm_in, lm_out = model.landmark_vertices(test.vertices), model.landmark_vertices(rec)
        rows.append({"method": f"X-VAE {'with' if use else 'without'} L_exp", "vae_epochs": 1,
                     "vertex_error_cm": float(np.linalg.norm(rec - test.vertices, axis=-1).mean()),
                     "landmark_error_cm": float(np.linalg.norm(lm_out[:, which] - lm_in[:, which], axis=-1).mean()),
                     "angle_correlation": angle_correlation(lmk.polygon_angles(lm_in), lmk.polygon_angles(lm_out))})
        print(rows[-1])
    return rows


def score_real(avatar: Path, weights_json: Path, weights: Path, ident) -> dict:
    """A real tracked sequence as the live service translates it: the avatar's rig driven by
    tracking's weights, anchored to the rig's b0, smoothed. Θ correlation per frame; ΔΘ against the
    sequence's mean; identity over frames; folded triangles at strengths 1, 1.5 and 2."""
    from magicmirror.facemodel import load_blendshapes
    from magicmirror.translation.avatar import read_weights_json, translate_weights

    rig = load_blendshapes(avatar / "blendshapes.npz")
    w, fps = read_weights_json(weights_json, rig.names)
    x = rig.evaluate(w).astype(np.float32)
    translator = Translator.create(rig.face_model, weights)
    y = translate_weights(translator, rig, w)
    ti, to = lmk.polygon_angles(rig.landmarks(x)), lmk.polygon_angles(rig.landmarks(y))
    f = ident.run(None, {"vertices": y})[0]
    f /= np.linalg.norm(f, axis=1, keepdims=True)
    sim = f @ f.T
    builtin = load_builtin()
    r = {
        "avatar": str(avatar),
        "weights": str(weights_json),
        "frames": len(x),
        "identity_coefficients": _identity_coefficient_stats(builtin, rig.b0),
        "angle_correlation": angle_correlation(ti, to),
        "expression_change_correlation": float(np.corrcoef((ti - ti.mean(0)).ravel(), (to - to.mean(0)).ravel())[0, 1]),
        "exaggeration": exaggeration_ratio(x, y, builtin.neutral),
        "identity_within_mean": float(sim[np.triu_indices(len(f), 1)].mean()),
        "flipped_triangles": {
            str(s): _flipped_fraction(x, translate_weights(translator, rig, w, s), rig.triangles)
            for s in (1.0, 1.5, 2.0)
        },
    }
    print("real sequence", r)
    return r


def _identity_coefficient_stats(model, b0: np.ndarray) -> dict:
    """Least-squares coefficients of b0 − mean in the pack's identity modes: rms and max |c|."""
    basis = model.identity_modes.reshape(len(model.identity_modes), -1).T.astype(np.float64)
    c = np.linalg.lstsq(basis, (b0 - model.neutral).ravel().astype(np.float64), rcond=None)[0]
    return {"rms": float(np.sqrt(np.mean(c**2))), "max_abs": float(np.abs(c).max())}


def _kernel_ms(path: Path, feeds: dict, runs: int = 20) -> dict[str, float]:
    """ONNX Runtime's per-node kernel time of one graph (one thread, ms a run), summed by op type
    and for the five costliest nodes."""
    o = ort.SessionOptions()
    o.intra_op_num_threads, o.inter_op_num_threads = 1, 1
    o.enable_profiling = True
    o.profile_file_prefix = str(path.with_suffix(""))
    sess = ort.InferenceSession(str(path), o, providers=["CPUExecutionProvider"])
    for _ in range(runs):
        sess.run(None, feeds)
    profile = Path(sess.end_profiling())
    by_node: dict[str, float] = collections.defaultdict(float)
    by_op: dict[str, float] = collections.defaultdict(float)
    for e in json.loads(profile.read_text()):
        if e.get("cat") == "Node" and e["name"].endswith("_kernel_time"):
            by_node[e["name"].removesuffix("_kernel_time")] += e["dur"] / runs / 1e3
            by_op[e["args"]["op_name"]] += e["dur"] / runs / 1e3
    profile.unlink()
    top = sorted(by_node.items(), key=lambda kv: -kv[1])[:5]
    return {"total": sum(by_op.values()), **{f"op {k}": v for k, v in sorted(by_op.items(), key=lambda kv: -kv[1])[:5]},
            **{f"node {k}": v for k, v in top}}


def ict_timing(runs: int) -> dict:
    """Per-frame translation of the ICT architecture, untrained: the VAEs as `magicmirror train
    --face-model ict` builds them (TrainConfig's latents, channels, K; the mesh pooling hierarchy),
    with their linear paths set to the PCA of a small generated set (zero training epochs), G as
    initialised; exported by export_models into a temporary folder (never kept) and run by the
    serving Translator on one thread, anchored to a person's neutral face, over that person's
    expressions in turn."""
    import torch

    from magicmirror.facemodel import load_face_model
    from magicmirror.translation.export import EncoderG, export_models, write_styles
    from magicmirror.translation.hierarchy import build_hierarchy
    from magicmirror.translation.networks import LatentMap
    from magicmirror.translation.styles import style_names
    from magicmirror.translation.training import TrainConfig, train_vae

    ict = get_settings().ict_files()
    if not ict.present():
        return {"ict_skipped": f"no ICT pack at {ict.pack} nor ICT-FaceKit source at {ict.source}"}
    torch.set_num_threads(1)
    model = load_face_model("ict", ict)
    data = generate(model, DataConfig(regular_identities=10, regular_expressions=6, caricature_base=60,
                                      caricature_expr_identities=10, caricature_expressions=6,
                                      test_identities=2, test_expressions=8))
    cfg = TrainConfig(threads=1, progress=False)
    vae_x, _, _ = train_vae(model, data.regular.vertices, data.regular.identity, cfg.latent_x, 0, cfg, "x")
    y = np.concatenate([data.caricature.vertices, data.caricature_expr.vertices])
    labels = np.concatenate([np.full(len(data.caricature), -1, np.int32), data.caricature_expr.identity])
    vae_y, id_y, _ = train_vae(model, y, labels, cfg.latent_y, 0, cfg, "y")
    g = LatentMap(cfg.latent_x, cfg.latent_y)
    test = data.regular_test
    seq = test.vertices[test.identity == 0]
    with tempfile.TemporaryDirectory(prefix="mm-ict-timing-") as tmp:
        weights = Path(tmp)
        export_models(weights, vae_x, vae_y, id_y, g, model.triangles, {"face_model": "ict", "mu_smo": 1e-3},
                      data.caricature_expr)
        write_styles(weights, model)
        styled = {name: Translator.create("ict", weights, threads=1, neutral=seq[0], shape_style=name)
                  for name in style_names()}
        translator = Translator.create("ict", weights, threads=1)
        translator.shape_style = None  # the trained mapping's own caricature: the graphs alone
        translator.set_neutral(seq[0])
        frame = iter(np.resize(np.arange(len(seq)), 10 * runs * (len(styled) + 1)))
        rounds: dict[str, list[float]] = {name: [] for name in ["", *styled]}
        cpu: dict[str, list[float]] = {name: [] for name in ["", *styled]}
        for _ in range(5):  # interleaved, so the machine's load hits every style alike
            for name, t in [("", translator), *styled.items()]:
                rounds[name].append(median_ms(lambda t=t: t.translate(seq[next(frame)]), runs=max(1, runs // 5)))
                cpu[name].append(median_ms(lambda t=t: t.translate(seq[next(frame)]), max(1, runs // 5), warmup=0,
                                            clock=time.thread_time))
        ms = float(np.median(rounds[""]))
        styled_ms = {name: float(np.median(rounds[name])) for name in styled}
        cpu_ms = {name or "unstyled": float(np.median(v)) for name, v in cpu.items()}
        encoder_ms = median_ms(lambda: translator.encode(seq[1:2]), runs=runs)
        code = translator.encode(seq[1:2])
        decoder_ms = median_ms(lambda: translator.decode(code), runs=runs)
        sizes_mb = {p.name: p.stat().st_size / 2**20 for p in sorted(weights.glob("*.onnx"))}
        kernels = {"encoder_g": _kernel_ms(weights / "encoder_g.onnx", {"vertices": seq[1:2]}),
                   "decoder": _kernel_ms(weights / "decoder.onnx", {"code": code})}
        with torch.no_grad():
            code_t, residual_t = EncoderG(vae_x, g)(torch.from_numpy(seq))
            ref = (vae_y.decode(code_t) + residual_t).numpy()
        onnx_vs_torch = float(np.abs(Translator.create("ict", weights, threads=1).translate_batch(seq) - ref).max())
    hierarchy = build_hierarchy(model.neutral, model.triangles)
    detail = {"vertices": model.n_vertices, "pooling_sizes": list(hierarchy.sizes),
              "proxy_level": hierarchy.proxy_level(cfg.proxy_max_vertices),
              "encoder_g_ms": encoder_ms, "decoder_ms": decoder_ms, "styled_ms": styled_ms,
              "thread_cpu_ms": cpu_ms, "onnx_mb": sizes_mb,
              "kernel_ms_per_run": kernels, "frames_cycled": len(seq), "runs": runs,
              "onnx_vs_pytorch_max_abs_cm": onnx_vs_torch,
              "load_average_1min": os.getloadavg()[0],
              "note": "untrained weights (timing only): the graphs of `magicmirror train --face-model ict`"}
    return {"ict_untrained_ms_median_1thread": ms, "ict_untrained": detail}


def pack_quality(name: str, weights: Path | None, runs: int) -> int:
    """Trained weights of another pack (e.g. `magicmirror train --face-model ict`, in the cache):
    ours and both baselines on its held-out generated identities, and the trained graph's time
    -> bench/results/translation_quality_<name>.json. The training data come from the cache the
    training filled (the same DataConfig), so nothing is generated twice."""
    from magicmirror.cli.train import cached_data, resolve_face_model
    from magicmirror.translation.serving import weights_dir_for

    cache = get_settings().cache_dir
    weights = weights or weights_dir_for(name, cache)
    if not (weights / "meta.json").is_file():
        print(f"skipped: no trained {name} weights in {weights} (run `magicmirror train --face-model {name}`)")
        return 0
    model = resolve_face_model(name)
    meta = json.loads((weights / "meta.json").read_text())
    test = cached_data(model, DataConfig(**meta["data"]), cache).regular_test
    ident = _identity_net(weights)
    x = test.vertices
    rows, _ = ours_and_baselines(Translator.create(name, weights), model, test, ident)
    seq = x[: test.identity.tolist().count(0)]
    one = Translator.create(name, weights, threads=1, neutral=seq[0])
    frame = iter(np.resize(np.arange(len(seq)), 10 * runs))
    timing = {"translate_ms_median_1thread": median_ms(lambda: one.translate(seq[next(frame)]), runs=runs),
              "load_average_1min": os.getloadavg()[0]}
    ok = rows[0]
    result = {"description": f"{name} pack ({model.n_vertices} vertices), trained weights from {weights}; "
                             f"held-out generated identities ({test.identity.max() + 1} people × "
                             f"{len(test) // (test.identity.max() + 1)} expressions)",
              "train_seconds": {k: v for k, v in json.loads((weights / "train_log.json").read_text()).items()
                                if k.startswith("seconds")} if (weights / "train_log.json").is_file() else None,
              "methods": rows, "timing": timing,
              "acceptance": {"identity_within_ge_0.95": ok["identity_within_mean"] >= 0.95,
                             "identity_across_le_0.7": ok["identity_across_mean"] <= 0.7,
                             "angle_correlation_ge_0.9": ok["angle_correlation"] >= 0.9,
                             "exaggeration_ge_1.5": ok["exaggeration"] >= 1.5,
                             "translate_le_10ms": timing["translate_ms_median_1thread"] <= 10.0}}
    print(result["acceptance"], timing)
    print(write_result(f"translation_quality_{name}", result))
    return 0


def _with_ict_timing(runs: int) -> int:
    """Add timing.ict_* to the existing translation_quality.json, leaving every other figure as is."""
    path = RESULTS_DIR / "translation_quality.json"
    result = json.loads(path.read_text())
    ict = ict_timing(runs)
    print(json.dumps(ict, indent=1))
    result["timing"] = {k: v for k, v in result["timing"].items() if not k.startswith("ict_")} | ict
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--weights", type=Path, default=PACKAGED / "builtin")
    ap.add_argument("--checkpoint", type=Path, default=None, help="torch checkpoint (default: the cache)")
    ap.add_argument("--quick", action="store_true", help="skip ablations, fewer timing runs")
    ap.add_argument("--real", nargs=2, type=Path, metavar=("AVATAR_DIR", "WEIGHTS_JSON"), action="append",
                    default=[], help="also score a real tracked sequence (builtin avatar + tracking's weights.json)")
    ap.add_argument("--ict-timing", action="store_true",
                    help="only time the ICT architecture (untrained) and add timing.ict_* to the existing JSON")
    ap.add_argument("--face-model", default="builtin",
                    help="another pack's trained weights (default: the cache's): quality and time only")
    args = ap.parse_args(argv)
    if args.ict_timing:
        return _with_ict_timing(runs=50 if args.quick else 200)
    if args.face_model != "builtin":
        weights = args.weights if args.weights != PACKAGED / "builtin" else None
        return pack_quality(args.face_model, weights, runs=50 if args.quick else 200)
    model = load_builtin()
    data = generate(model, DataConfig())
    test = data.regular_test
    ident = _identity_net(args.weights)
    translator = Translator.create("builtin", args.weights)
    x = test.vertices
    rows, base3d = ours_and_baselines(translator, model, test, ident)
    gain = max(1.5, rows[0]["exaggeration"])
    per_frame = score("ours, per-frame codes (paper)", x, translate_people(translator, test, anchored=False),
                      model, test, ident)
    strengths = [
        {
            "strength": s,
            **{
                k: v
                for k, v in score(
                    f"ours, strength {s}", x, translate_people(translator, test, s), model, test, ident
                ).items()
                if k != "method"
            },
        }
        for s in (0.0, 0.5, 1.5, 2.0)
    ]
    seq = x[: test.identity.tolist().count(0)]
    translator.set_neutral(seq[0])
    translator.reset()
    timing = {
        "translate_ms_median_1thread": median_ms(lambda: translator.translate(seq[0]), runs=100 if args.quick else 500),
        "encoder_g_ms": median_ms(lambda: translator.encode(seq[:1]), runs=200),
        "decoder_ms": median_ms(lambda: translator.decode(translator.encode(seq[:1])), runs=200),
        "landmark_laplacian_baseline_ms": median_ms(lambda: base3d(seq[0]), runs=100),
    }
    timing["decoder_ms"] -= timing["encoder_g_ms"]
    # The machine is shared: the load average says how far these times are from an idle CPU.
    timing["load_average_1min"] = os.getloadavg()[0]
    previous = RESULTS_DIR / "translation_quality.json"
    if previous.is_file():  # the ICT figures come from --ict-timing runs: keep the last one
        timing |= {k: v for k, v in json.loads(previous.read_text()).get("timing", {}).items() if k.startswith("ict_")}
    print(timing)
    result = {
        "description": "builtin pack (468 vertices); held-out generated identities "
        f"({test.identity.max() + 1} people × {len(test) // (test.identity.max() + 1)} expressions); "
        "real tracked sequences (--real) in real_sequences",
        "methods": rows,
        "strength_sweep": strengths,
        "timing": timing,
    }
    result["real_sequences"] = [score_real(a, wj, args.weights, ident) for a, wj in args.real]
    ckpt = args.checkpoint or Path.home() / ".cache/magicmirror/translation/builtin/checkpoint.pt"
    if not args.quick and ckpt.is_file():
        result.update(_torch_rows(model, data, args.weights, ckpt, test, ident, args.quick, gain))
    elif not ckpt.is_file():
        result["ablations_skipped"] = f"no training checkpoint at {ckpt}"
    result.setdefault("ablations", []).insert(0, per_frame)
    ok = rows[0]
    result["acceptance"] = {
        "identity_within_ge_0.95": ok["identity_within_mean"] >= 0.95,
        "identity_across_le_0.7": ok["identity_across_mean"] <= 0.7,
        "angle_correlation_ge_0.9": ok["angle_correlation"] >= 0.9,
        "exaggeration_ge_1.5": ok["exaggeration"] >= 1.5,
        "beats_baselines_identity": all(ok["identity_within_mean"] >= r["identity_within_mean"] for r in rows[1:]),
        "beats_baselines_expression": all(ok["expression_change_correlation"] >= r["expression_change_correlation"]
                                          for r in rows[1:]),
        "translate_le_2ms": timing["translate_ms_median_1thread"] <= 2.0,
        "onnx_vs_pytorch_le_1e-4": result.get("onnx_vs_pytorch_max_abs_cm", 1.0) <= 1e-4,
    }
    print(result["acceptance"])
    print(write_result("translation_quality", result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
