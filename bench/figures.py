"""`python -m bench.figures`: the README's plots and renders, from bench/results/*.json and the
builtin pack (our own data only: no fixture photo or anything made from one is drawn).

Writes docs/figures/static_stages.png (per-stage time bars), live_latency.png (latency
percentiles per live scenario), caricatures.png (builtin faces at strength 0, 1, 2, as served: the
default shape style), caricature_styles.png (every shape style at strength 0, 1, 2), heads.png
(generated whole heads, regular and caricature) and texture_styles.png (every texture style on a
generated builtin face)."""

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


def heads() -> Path:
    """Generated whole heads (builtin pack, random identities, template hair and skin colours):
    regular and caricature (strength 1), front and three-quarter views."""
    from magicmirror.avatar.head_assets import build_head_assets, head_renders
    from magicmirror.facemodel.library import load_builtin
    from magicmirror.texture.head_fill import pad_head_texture, template_head_texture
    from magicmirror.translation.serving import Translator

    model = load_builtin()
    translator = Translator.create("builtin")
    rng = np.random.default_rng(7)
    looks = [((60, 42, 30), (224, 182, 160)), ((25, 20, 18), (170, 120, 92)), ((150, 95, 50), (236, 200, 180))]
    rows = [[], []]
    for hair, skin in looks:
        b0 = model.shape(identity=rng.standard_normal(len(model.identity_modes))).astype(np.float64)
        assets = build_head_assets([], [], b0, model.triangles, None)
        side = 512
        assets.atlas = np.concatenate([np.full((side, side, 3), skin, np.uint8),
                                       pad_head_texture(template_head_texture(assets.head, hair, skin), side)], axis=1)
        translator.set_neutral(b0)
        caricature = translator.translate_batch(b0[None].astype(np.float32), 1.0)[0]
        for row, face in zip(rows, (b0, caricature), strict=True):
            views = head_renders(assets, face, {"front": 0.0, "left": 35.0}, size=320)
            row.extend(views.values())
    grid = np.concatenate([np.concatenate(r, axis=1) for r in rows], axis=0)
    fig, ax = plt.subplots(figsize=(12, 4.2))
    ax.imshow(grid)
    ax.set_axis_off()
    ax.set_title("Generated heads (builtin pack, random identities): regular (top), caricature at strength 1 (bottom)")
    return _save(fig, "heads.png")


def texture_styles() -> Path:
    """Every style on a generated builtin person: a painted face photographed from 5 views under a
    side light over a wall, fused once (person masks, landmarks) and drawn in each style."""
    from magicmirror.facemodel.library import load_builtin
    from magicmirror.texture import build_texture
    from magicmirror.texture import synthetic as synth
    from magicmirror.texture.build import restyle
    from magicmirror.texture.render import orbit_camera, render
    from magicmirror.texture.stylize import NAMED_STYLES
    from magicmirror.texture.uv_layout import choose_layout

    model = load_builtin()
    person = model.shape(identity=np.random.default_rng(5).standard_normal(len(model.identity_modes)))
    person = person.astype(np.float64)
    layout = choose_layout(person, model.triangles, model.uv, model.triangle_uv)
    landmarks = model.landmark_vertices(person)
    painted = synth.painted_face(person, model.triangles, layout, landmarks, 512, seed=2)
    lit = synth.lit_texture(painted, person, model.triangles, layout, np.array([0.6, 0.4, 0.7]), ambient=0.45)
    images, cameras, masks = synth.photograph(person, model.triangles, layout, lit, (0, 25, -25, 50, -50), 512)
    result = build_texture(images, cameras, person, model.triangles, layout.uv, layout.triangle_uv, style="cel",
                           size=512, person_masks=masks, landmarks=landmarks)
    styles = ["none", *NAMED_STYLES, "random"]
    tiles = []
    for style in styles:
        texture = result.photo_texture if style == "none" else restyle(result, style)
        views = [render(person, model.triangles, result.uv, result.triangle_uv, texture,
                        orbit_camera(person, yaw, size=256), background=(250, 250, 250))[0] for yaw in (0.0, 35.0)]
        tiles.append(np.concatenate(views, axis=0))
    fig, ax = plt.subplots(figsize=(1.3 * len(styles), 3.0))
    ax.imshow(np.concatenate(tiles, axis=1))
    ax.set_xticks([128 + 256 * i for i in range(len(styles))], styles)
    ax.set_yticks([])
    ax.set_title("Texture styles on a generated builtin face (photographed in 5 views, fused once, drawn once)")
    return _save(fig, "texture_styles.png")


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


FIGURES_BY_NAME = {f.__name__: f for f in (static_stages, live_latency, caricatures, caricature_styles, heads,
                                                 texture_styles)}


def main(argv: list[str] | None = None) -> int:
    """`python -m bench.figures [NAME ...]`: the named figures (default: all)."""
    import sys

    names = (sys.argv[1:] if argv is None else argv) or list(FIGURES_BY_NAME)
    for name in names:
        print(FIGURES_BY_NAME[name]())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
