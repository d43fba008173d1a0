"""Texture stage on the multiview fixture sets: background leak, seams, whether the view labels show
through each style, harmonization, fill, Eq. 4 seam energy, and the stage's time for 5 views.

    python -m bench.texture [--style cel] [--size 1024] [--runs 3] [--sets S1,S3,yangmi,scarlett] [--timing-only]

Cameras and b0 come from the project's static modeling (landmarks -> reconstruct) on the same
photos; person masks from perception.segmentation. Timed (single-threaded, facegeo_S1_lab V1-V5):
segmentation and build_texture. Every named style is drawn from the same fused photo texture
(restyle), so the figures compare styles, not runs. Writes bench/results/texture.json, the labels
as texture_labels_{graphcut,bestview}.png (seams in cyan) and texture_<set>_<style>.png.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from bench.common import RESULTS_DIR, write_result  # noqa: E402
from magicmirror.settings import get_settings

MULTIVIEW = Path(__file__).resolve().parents[2] / "shared/fixtures/faces/multiview"
SETS = {
    "S1": ("facegeo_S1_lab", ("V1.png", "V2.png", "V3.png", "V4.png", "V5.png")),
    "S3": ("facegeo_S3_man_phone", ("v1.png", "v2.png", "v3.png", "v4.png", "v5.png", "v6.png")),
    "yangmi": ("photomaker_yangmi", ("yangmi_1.jpg", "yangmi_2.jpeg", "yangmi_3.jpg", "yangmi_4.jpg",
                                     "yangmi_5.jpg", "yangmi_6.jpg")),
    "scarlett": ("photomaker_scarlett", ("scarlett_0.jpg", "scarlett_1.jpg", "scarlett_2.jpg", "scarlett_3.jpg")),
}
TIMED_SET = "S1"
LEAK_MAX, SEAM_MAX, INVISIBLE_MARGIN, HARMONIZE_MIN, TIME_MAX = 0.001, 2.0, 1.0, 0.5, 6.0


def face_triangles(model, b0: np.ndarray) -> np.ndarray:
    """(f,) bool: the face region, triangles seen from the front inside the face oval."""
    from magicmirror.texture.face_region import FACE_OVAL, frontal_face_triangles

    return frontal_face_triangles(b0, model.triangles, model.landmark_vertices(b0)[list(FACE_OVAL)])


def static_model(images, names):
    from magicmirror.avatar.build import detect_landmarks
    from magicmirror.facemodel.library import default_face_model_name, load_face_model
    from magicmirror.perception import create_landmarker
    from magicmirror.reconstruction.static_modeling import reconstruct

    ict = get_settings().ict_files()
    model = load_face_model(default_face_model_name(ict), ict)
    landmarks, _ = detect_landmarks(images, names, create_landmarker(get_settings().model_dir))
    return model, reconstruct(images, landmarks, names, model)


def _build(images, model, static, masks, style, size):
    from magicmirror.texture import build_texture

    return build_texture(images, static.cameras, static.b0, model.triangles, model.uv, model.triangle_uv,
                         style=style, seed=0, size=size, face_triangles=face_triangles(model, static.b0),
                         person_masks=masks, landmarks=model.landmark_vertices(static.b0))


def _write_png(name: str, rgb: np.ndarray) -> None:
    cv2.imwrite(str(RESULTS_DIR / name), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def measure_set(key: str, size: int, styles: list[str]) -> dict:
    """One fixture set: build once with the photo texture, every style restyled from it."""
    from magicmirror.avatar.build import person_masks
    from magicmirror.media.images import read_image
    from magicmirror.texture.build import restyle
    from magicmirror.texture.metrics import background_leak, seam_delta_e

    folder, views = SETS[key]
    images = [read_image(MULTIVIEW / folder / v) for v in views]
    model, static = static_model(images, list(views))
    masks = person_masks(images, [], get_settings().model_dir)
    result = _build(images, model, static, masks, "cel", size)
    unmasked = _build(images, model, static, None, "none", size)
    seam = seam_delta_e(result.photo_texture, result.labels)
    before, after = result.overlap_delta_e
    out = {"photos": f"{folder} " + " ".join(views), "fill_fraction": round(result.fill_fraction, 5),
           "views_used": result.views_used,
           "background_leak": round(background_leak(result.labels, result.source_pixel, masks), 6),
           "background_leak_without_masks": round(background_leak(unmasked.labels, unmasked.source_pixel, masks), 6),
           "seam_ciede2000_median_style_none": seam["boundary"], "seam_pairs": seam["pairs"],
           "overlap_delta_e_before_after": [round(before, 3), round(after, 3)],
           "harmonization_reduction": round(1.0 - after / max(before, 1e-9), 4),
           "rejected_samples": result.rejected, "styles": {}}
    _write_png(f"texture_{key}_none.png", result.photo_texture)
    for style in styles:
        texture = restyle(result, style)
        figures = seam_delta_e(texture, result.labels)
        figures["invisible"] = figures["boundary"] <= figures["within"] + INVISIBLE_MARGIN
        out["styles"][style] = figures
        _write_png(f"texture_{key}_{style}.png", texture)
    out["labels_invisible_every_style"] = all(f["invisible"] for f in out["styles"].values())
    if key == TIMED_SET:
        from magicmirror.texture.assets import labels_image

        for name, labels in (("graphcut", result.labels), ("bestview", result.best_view_labels)):
            _write_png(f"texture_labels_{name}.png", labels_image(labels, result.photo_texture))
        out["seam_energy_graph_cut"] = round(result.seam_energy, 2)
        out["seam_energy_best_view"] = round(result.seam_energy_best_view, 2)
        out["seam_energy_reduction"] = round(1.0 - result.seam_energy / max(result.seam_energy_best_view, 1e-9), 4)
    return out


def time_stage(style: str, size: int, runs: int) -> dict:
    """Segmentation + build_texture on the timed set's 5 views, median of runs (wall and CPU)."""
    from magicmirror.avatar.build import person_masks
    from magicmirror.media.images import read_image

    folder, views = SETS[TIMED_SET]
    images = [read_image(MULTIVIEW / folder / v) for v in views]
    model, static = static_model(images, list(views))
    person_masks(images[:1], [], get_settings().model_dir)  # model load outside the timing, as in a running worker
    walls, cpus, result = [], [], None
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        masks = person_masks(images, [], get_settings().model_dir)
        result = _build(images, model, static, masks, style, size)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return {"style": style, "texture_stage_s_median": round(float(np.median(walls)), 3),
            "texture_stage_s_runs": [round(t, 3) for t in walls],
            "texture_stage_cpu_s_median": round(float(np.median(cpus)), 3),
            "stage_timings_s_last_run": {k: round(v, 3) for k, v in result.timings.items()}}


def main(argv: list[str] | None = None) -> int:
    from magicmirror.texture.stylize import NAMED_STYLES

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--style", default="cel", help="the style of the timed runs")
    parser.add_argument("--size", type=int, default=1024)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--sets", default=",".join(SETS))
    parser.add_argument("--timing-only", action="store_true", help="only time the stage; write nothing")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    if args.timing_only:
        print("timing:", time_stage(args.style, args.size, args.runs), "load", os.getloadavg()[0])
        return 0
    styles = [*NAMED_STYLES, "random"]
    sets = {key: measure_set(key, args.size, styles) for key in args.sets.split(",")}
    timing = time_stage(args.style, args.size, args.runs)
    worst_leak = max(s["background_leak"] for s in sets.values())
    worst_seam = max(s["seam_ciede2000_median_style_none"] for s in sets.values())
    worst_harm = min(s["harmonization_reduction"] for s in sets.values())
    data = {
        "texture_size": args.size, "face_region": "triangles seen from the front inside the face oval",
        "sets": sets, "timing": timing, "load_average_1min": round(os.getloadavg()[0], 2),
        "acceptance": {
            "background_leak_le_0.001": worst_leak <= LEAK_MAX,
            "seam_ciede2000_le_2.0_style_none": worst_seam <= SEAM_MAX,
            "labels_invisible_every_style": all(s["labels_invisible_every_style"] for s in sets.values()),
            "harmonization_ge_50pct": worst_harm >= HARMONIZE_MIN,
            "fill_ge_0.98_S1": sets[TIMED_SET]["fill_fraction"] >= 0.98 if TIMED_SET in sets else None,
            "time_le_6s_wall": timing["texture_stage_s_median"] <= TIME_MAX,
            "time_le_6s_cpu": timing["texture_stage_cpu_s_median"] <= TIME_MAX},
        "note": "harmonization: mean CIE76 Lab distance between two views' colours where both see a texel, "
                "on the 128² grid of area-averaged texels the gains are fitted on; seams and label "
                "visibility: median CIEDE2000 of 4-neighbour texel pairs; wall time on the shared 2-core "
                "machine includes waiting for the CPU (see load_average_1min)",
    }
    path = write_result("texture", data)
    for key, figures in sets.items():
        print(key, {k: v for k, v in figures.items() if k != "styles"})
        for style, f in figures["styles"].items():
            print(f"  {style}: {f}")
    print("timing:", timing)
    print("acceptance:", data["acceptance"])
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
