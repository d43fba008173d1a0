"""`python -m bench.figures`: the README's plots and renders, from bench/results/*.json and the
builtin pack (our own data only: no fixture photo or anything made from one is drawn).

Writes docs/figures/static_stages.png (per-stage time bars), live_latency.png (latency
percentiles per live scenario), caricatures.png (builtin faces at strength 0, 1, 2, as served: the
default shape style) and caricature_styles.png (every shape style at strength 0, 1, 2)."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def static_stages() -> Path:
    data = json.loads((RESULTS / "static_modeling.json").read_text())
    fig, ax = plt.subplots(figsize=(7, 2.6))
    for row, result in enumerate(data["results"]):
        left = 0.0
        for stage, seconds in result["stages_s_median"].items():
            if stage == "total":
                continue
            ax.barh(row, seconds, left=left, label=stage if row == 0 else None)
            left += seconds
    ax.set_yticks(range(len(data["results"])), [f"{r['pack']} ({r['n_vertices']} v)" for r in data["results"]])
    ax.set_xlabel("seconds, 5 views of 1024² (median of runs)")
    ax.legend(ncol=5, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.35))
    ax.set_title("Static modeling per stage")
    return _save(fig, "static_stages.png")


def live_latency() -> Path:
    data = json.loads((RESULTS / "live.json").read_text())
    scenarios = {"1 session": data["one_session_30fps"], "1 session, split": data["one_session_30fps_split"]}
    for i, s in enumerate(data.get("four_sessions_30fps", [])):
        scenarios[f"4 sessions #{i + 1}"] = s
    names = list(scenarios)
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7, 3))
    for k, p in enumerate(("p50_ms", "p95_ms", "p99_ms")):
        ax.bar(x + (k - 1) * 0.27, [scenarios[n][p] for n in names], 0.27, label=p.replace("_ms", ""))
    ax.axhline(60, color="k", lw=0.8, ls="--", label="p95 budget 60 ms")
    ax.set_xticks(x, names, fontsize=8)
    ax.set_ylabel("frame → result, ms")
    ax.set_title(f"Live latency at 30 fps (load average {data.get('load_average_1m_at_start', '?')})")
    ax.legend(fontsize=8)
    return _save(fig, "live_latency.png")


def caricatures() -> Path:
    from magicmirror.facemodel.library import load_builtin
    from magicmirror.texture.render import orbit_camera, render
    from magicmirror.translation.serving import Translator

    model = load_builtin()
    translator = Translator.create("builtin")
    rng = np.random.default_rng(3)
    people = [model.shape(identity=rng.standard_normal(len(model.identity_modes))) for _ in range(3)]
    grey = np.full((8, 8, 3), 200, np.uint8)
    tiles = []
    for person in people:
        row = []
        translator.set_neutral(person)  # as a session does: the person's own neutral face
        for strength in (0.0, 1.0, 2.0):
            out = translator.translate_batch(person[None], strength=strength)[0]
            cam = orbit_camera(person, 25.0, size=256)
            image, _ = render(out, model.triangles, model.uv, model.triangle_uv, grey, cam)
            row.append(image)
        tiles.append(np.concatenate(row, axis=1))
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.imshow(np.concatenate(tiles, axis=0))
    ax.set_xticks([128, 384, 640], ["strength 0 (regular)", "1", "2"])
    ax.set_yticks([])
    ax.set_title("Builtin-pack faces translated to caricature (classic style)")
    return _save(fig, "caricatures.png")


def caricature_styles() -> Path:
    """Two generated identities (coefficients of σ 1 and σ 2) × every shape
    style × strengths 0, 1, 2, plus a smile at strength 1; each person's tiles share one camera,
    so sizes compare."""
    from magicmirror.facemodel.library import load_builtin
    from magicmirror.texture.render import orbit_camera, render
    from magicmirror.translation.data import smile_weights
    from magicmirror.translation.serving import Translator
    from magicmirror.translation.styles import style_names

    model = load_builtin()
    rng = np.random.default_rng(11)
    people = [model.shape(identity=scale * rng.standard_normal(len(model.identity_modes))) for scale in (1.0, 2.0)]
    smile = smile_weights(model)  # a laughing mouth: smile and a little jaw
    shots = [(0.0, False), (1.0, False), (2.0, False), (1.0, True)]
    meshes = {}
    for name in style_names():
        translator = Translator.create("builtin", shape_style=name)
        for p, person in enumerate(people):
            translator.set_neutral(person)
            for k, (strength, smiling) in enumerate(shots):
                shape = person + (np.tensordot(smile, model.expression_modes, 1) if smiling else 0.0)
                meshes[name, p, k] = translator.translate_batch(shape[None].astype(np.float32), strength=strength)[0]
    cameras = [orbit_camera(np.concatenate([v for (_, q, _), v in meshes.items() if q == p]), 20.0, size=200,
                            fill=1.2)
               for p in range(len(people))]
    grey = np.full((8, 8, 3), 200, np.uint8)
    rows = [np.concatenate([render(meshes[name, p, k], model.triangles, model.uv, model.triangle_uv, grey,
                                   cameras[p])[0] for p in range(len(people)) for k in range(len(shots))], axis=1)
            for name in style_names()]
    fig, ax = plt.subplots(figsize=(11, 6.2))
    ax.imshow(np.concatenate(rows, axis=0))
    labels = ["regular", "strength 1", "strength 2", "laughing, 1"] * 2
    ax.set_xticks([100 + 200 * i for i in range(8)], labels, fontsize=8)
    ax.set_yticks([100 + 200 * i for i in range(len(rows))], list(style_names()))
    ax.set_title("Shape styles on two generated identities (builtin pack): σ 1 (left), σ 2 (right)")
    return _save(fig, "caricature_styles.png")


def _save(fig, name: str) -> Path:
    FIGURES.mkdir(parents=True, exist_ok=True)
    path = FIGURES / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> int:
    for make in (static_stages, live_latency, caricatures, caricature_styles):
        print(make())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
