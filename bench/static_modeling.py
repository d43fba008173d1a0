"""Static modeling wall time: 5 photos of 1024² (FaceGeo S1 lab views, resized) -> avatar folder.

`python -m bench.static_modeling [--runs N] [--packs builtin,ict]` prints per-stage seconds (median
over runs) and writes bench/results/static_modeling.json. Budget: ≤ 20 s with the builtin pack on the
2-core machine (the paper: ~3 min on a desktop with a GPU). Single-threaded BLAS, one LiteRT thread.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from bench.common import write_result  # noqa: E402
from magicmirror.settings import get_settings  # noqa: E402

FIXTURES = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "faces" / "multiview" / "facegeo_S1_lab"
BUDGET_S = 20.0


def prepare_photos(folder: Path, n: int = 5, size: int = 1024) -> list[Path]:
    """The first n views resized to size² PNGs in folder."""
    out = []
    for src in sorted(FIXTURES.glob("*.png"))[:n]:
        img = cv2.imread(str(src), cv2.IMREAD_COLOR)
        path = folder / src.name
        cv2.imwrite(str(path), cv2.resize(img, (size, size), interpolation=cv2.INTER_CUBIC))
        out.append(path)
    return out


def run(pack: str, photos: list[Path], runs: int, work: Path) -> dict:
    from magicmirror.avatar.build import BuildOptions, build_avatar
    from magicmirror.facemodel.library import load_face_model
    from magicmirror.perception import create_landmarker

    load_face_model(pack, get_settings().ict_files())  # building the ICT cache is set-up, not part of a build
    landmarker = create_landmarker(get_settings().model_dir, threads=1)
    stage_times, stage_cpus, walls, cpus, docs = [], [], [], [], []
    for i in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        doc = build_avatar(
            photos,
            work / f"{pack}{i}",
            get_settings().installation(),
            BuildOptions(face_model=pack),
            landmarker=landmarker,
        )
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        stage_times.append(doc["timings_s"])
        stage_cpus.append(doc["timings_cpu_s"])
        docs.append(doc)
    stages = {k: float(np.median([t.get(k, 0.0) for t in stage_times])) for k in stage_times[0]}
    stages_cpu = {k: float(np.median([t.get(k, 0.0) for t in stage_cpus])) for k in stage_cpus[0]}
    last = docs[-1]
    return {"pack": pack, "n_vertices": last["n_vertices"], "runs": runs,
            "wall_s_median": float(np.median(walls)), "wall_s_all": [round(w, 3) for w in walls],
            "cpu_s_median": float(np.median(cpus)),
            "stages_s_median": {k: round(v, 3) for k, v in stages.items()},
            "stages_cpu_s_median": {k: round(v, 3) for k, v in stages_cpu.items()},
            "reprojection_error_iod_before": last["reprojection_error_iod_before"],
            "reprojection_error_iod_after": last["reprojection_error_iod_after"],
            "photo_consistency_before": last["photo_consistency_before"],
            "photo_consistency_after": last["photo_consistency_after"],
            "n_correspondences": last["n_correspondences"], "refined": last["refined"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--packs", default="builtin,ict")
    args = parser.parse_args(argv)
    if not FIXTURES.is_dir():
        print(f"fixtures not found at {FIXTURES}")
        return 1
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        photos = prepare_photos(work)
        for pack in args.packs.split(","):
            r = run(pack, photos, args.runs, work)
            results.append(r)
            print(f"{pack}: {r['n_vertices']} vertices, wall {r['wall_s_median']:.2f} s, CPU {r['cpu_s_median']:.2f} s "
                  f"(median of {r['runs']}; "
                  f"budget {BUDGET_S:.0f} s for builtin); error/IOD {r['reprojection_error_iod_before']:.4f} -> "
                  f"{r['reprojection_error_iod_after']:.4f}")
            for stage, s in r["stages_s_median"].items():
                cpu = r["stages_cpu_s_median"].get(stage)  # reconstruction's own stages are timed in wall only
                print(f"  {stage:>18s} {s:7.3f} s" + (f"  (CPU {cpu:.3f} s)" if cpu is not None else ""))
    path = write_result("static_modeling", {
        "what": "magicmirror avatar build, 5 views of FaceGeo S1 lab resized to 1024x1024, the default "
                "options (style cel, the whole head)",
        "budget_s": BUDGET_S, "threads": 1, "results": results,
        "load_average_1_5_15": [round(x, 2) for x in os.getloadavg()],
        "note": "wall includes reading photos, landmarks, static modeling, texture, the head and writing "
                "the folder (caricature.glb and VRMs: stage caricature); stages_cpu_s_median: process time "
                "per stage (avatar.json timings_cpu_s); the "
                "machine is shared by several engineers (see load_average), so compare stages within one "
                "run; cpu_s (process time) is less sensitive to the sharing"})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
