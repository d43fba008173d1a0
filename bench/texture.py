"""Texture stage on facegeo_S1_lab: fill of the face region, views used, Eq. 4 seam energy of the
graph-cut labeling against the best-view (Eq. 5 only) labeling, and the stage's time for 5 views.

    python -m bench.texture [--style comic] [--size 1024] [--runs 3]

Cameras and b0 come from the project's static modeling (landmarks -> reconstruct) on the same
photos; only build_texture is timed, single-threaded. Writes bench/results/texture.json and the two
labelings as bench/results/texture_labels_{graphcut,bestview}.png (with seams in cyan).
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

PHOTOS = Path(__file__).resolve().parents[2] / "shared/fixtures/faces/multiview/facegeo_S1_lab"
VIEWS = ("V1.png", "V2.png", "V3.png", "V4.png", "V5.png")


def face_triangles(model, b0: np.ndarray) -> np.ndarray:
    """(f,) bool: the face region, triangles seen from the front inside the face oval."""
    from magicmirror.texture.face_region import FACE_OVAL, frontal_face_triangles

    return frontal_face_triangles(b0, model.triangles, model.landmark_vertices(b0)[list(FACE_OVAL)])


def static_model(images, names):
    from magicmirror.avatar.build import detect_landmarks
    from magicmirror.facemodel.library import default_face_model_name, load_face_model
    from magicmirror.reconstruction.static_modeling import reconstruct

    model = load_face_model(default_face_model_name())
    landmarks, _ = detect_landmarks(images, names)
    return model, reconstruct(images, landmarks, names, model)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--style", default="comic")
    parser.add_argument("--size", type=int, default=1024)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    from magicmirror.media.images import read_image
    from magicmirror.texture import build_texture
    from magicmirror.texture.assets import labels_image

    images = [read_image(PHOTOS / v) for v in VIEWS]
    model, static = static_model(images, list(VIEWS))
    face = face_triangles(model, static.b0)
    times, cpu, result = [], [], None
    for _ in range(args.runs):
        t0, c0 = time.perf_counter(), time.process_time()
        result = build_texture(images, static.cameras, static.b0, model.triangles, model.uv,
                               model.triangle_uv, style=args.style, seed=0, size=args.size,
                               face_triangles=face)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    reduction = 1.0 - result.seam_energy / max(result.seam_energy_best_view, 1e-9)
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    for name, labels in (("graphcut", result.labels), ("bestview", result.best_view_labels)):
        cv2.imwrite(str(RESULTS_DIR / f"texture_labels_{name}.png"),
                    cv2.cvtColor(labels_image(labels, result.texture), cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(RESULTS_DIR / "texture_texture.png"), cv2.cvtColor(result.texture, cv2.COLOR_RGB2BGR))
    data = {
        "photos": "facegeo_S1_lab " + " ".join(VIEWS), "face_model": model.name, "style": args.style,
        "texture_size": args.size, "uv_source": result.uv_source,
        "face_region": "triangles seen from the front inside the face oval (face_region.py)",
        "fill_fraction": round(result.fill_fraction, 5), "views_used": result.views_used,
        "seam_energy_graph_cut": round(result.seam_energy, 2),
        "seam_energy_best_view": round(result.seam_energy_best_view, 2),
        "seam_energy_reduction": round(reduction, 4),
        "texture_stage_s_median": round(float(np.median(times)), 3),
        "texture_stage_s_runs": [round(t, 3) for t in times],
        "texture_stage_cpu_s_median": round(float(np.median(cpu)), 3),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "stage_timings_s_last_run": {k: round(v, 3) for k, v in result.timings.items()},
        "acceptance": {"fill_ge_0.98": result.fill_fraction >= 0.98,
                       "views_used_ge_3": len(result.views_used) >= 3,
                       "seam_reduction_ge_0.30": reduction >= 0.30,
                       "time_le_10s_wall": float(np.median(times)) <= 10.0,
                       "time_le_10s_cpu": float(np.median(cpu)) <= 10.0},
        "note": "wall time on the shared 2-core machine includes waiting for the CPU (see load_average_1min); "
                "cpu is the process's own CPU time, single-threaded",
    }
    path = write_result("texture", data)
    for k, v in data.items():
        print(f"{k}: {v}")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
