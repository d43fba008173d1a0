"""`magicmirror landmarks VIDEO --json OUT` with its default options against MediaPipe's own FaceMesh
(mediapipe 0.10.21, max_num_faces=1, refine_landmarks=False, video mode), both pinned to one core,
in one run, on a fixture talking-head video.

`python -m bench.landmarks_cli` prints the figures and writes bench/results/landmarks_cli.json.
Each side runs as a whole command twice: on the whole clip and on its first SHORT frames; the
per-frame cost is the difference of the two wall times over the difference of the frame counts, so
start-up (imports, model loading) cancels and decoding, inference and the JSON output count on both
sides. The repetitions alternate the two sides; the medians are compared.

mediapipe 0.10.21 needs numpy < 2 and protobuf < 5, which the project's venv does not have: it is
installed once into its own venv in the cache (MM_CACHE_DIR, default ~/.cache/magicmirror).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from bench.common import write_result

FACES = Path(__file__).resolve().parents[1].parent / "shared/fixtures/faces"
CLIP = FACES / "videos/liveportrait/d9.mp4"  # man with glasses, talking, 587 frames of 512×480
SHORT = 60
MEDIAPIPE = "mediapipe==0.10.21"

MEDIAPIPE_SCRIPT = """
import json, sys, cv2, mediapipe as mp
src, out = sys.argv[1], sys.argv[2]
cap = cv2.VideoCapture(src)
frames = []
with mp.solutions.face_mesh.FaceMesh(static_image_mode=False, max_num_faces=1,
                                     refine_landmarks=False) as mesh:
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        h, w = bgr.shape[:2]
        res = mesh.process(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        faces = [[[round(p.x * w, 2), round(p.y * h, 2), round(p.z * w, 2)] for p in f.landmark]
                 for f in (res.multi_face_landmarks or [])]
        frames.append({"index": len(frames), "faces": faces})
open(out, "w").write(json.dumps({"frames": frames}, separators=(",", ":")))
"""


def mediapipe_python() -> Path:
    """The python of a cached venv holding mediapipe 0.10.21 (made on first use)."""
    cache = Path(os.environ.get("MM_CACHE_DIR", Path.home() / ".cache/magicmirror"))
    venv = cache / "mediapipe-venv"
    python = venv / "bin/python"
    ready = python.exists() and subprocess.run([str(python), "-c", "import mediapipe"],
                                               capture_output=True).returncode == 0
    if not ready:
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "--quiet", MEDIAPIPE], check=True)
    return python


def first_frames(src: Path, n: int, dst: Path) -> int:
    """Write src's first n frames to dst (MP4); returns how many were written."""
    cap = cv2.VideoCapture(str(src))
    fps = cap.get(cv2.CAP_PROP_FPS) or 25.0
    writer = None
    written = 0
    while written < n:
        ok, bgr = cap.read()
        if not ok:
            break
        if writer is None:
            writer = cv2.VideoWriter(str(dst), cv2.VideoWriter_fourcc(*"mp4v"), fps, bgr.shape[1::-1])
        writer.write(bgr)
        written += 1
    if writer is not None:
        writer.release()
    return written


def frame_count(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.grab():
        n += 1
    return n


def faces_found(path: Path) -> int:
    """Frames of a landmarks JSON with at least one face."""
    return sum(1 for f in json.loads(path.read_text())["frames"] if f["faces"])


def wall_s(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(["taskset", "-c", "0", *cmd], check=True, capture_output=True)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--video", type=Path, default=CLIP)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    if not args.video.is_file():
        print(f"skipped: {args.video} not found (../shared fixtures absent)")
        return 0
    mp_python = mediapipe_python()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        short = tmp / "short.mp4"
        n_short, n_full = first_frames(args.video, SHORT, short), frame_count(args.video)
        script = tmp / "facemesh.py"
        script.write_text(MEDIAPIPE_SCRIPT)
        sides = {
            "ours": lambda v: [sys.executable, "-m", "magicmirror.cli.main", "landmarks", str(v),
                               "--json", str(tmp / "ours.json")],
            "mediapipe": lambda v: [str(mp_python), str(script), str(v), str(tmp / "mp.json")],
        }
        per_frame: dict[str, list[float]] = {name: [] for name in sides}
        for _ in range(args.repeats):
            for name, cmd in sides.items():
                part, full = wall_s(cmd(short)), wall_s(cmd(args.video))  # the full run's JSON is kept
                per_frame[name].append((full - part) / (n_full - n_short) * 1e3)
        with_face = {name: faces_found(tmp / out) for name, out in (("ours", "ours.json"), ("mediapipe", "mp.json"))}
    ms = {name: float(np.median(v)) for name, v in per_frame.items()}
    ratio = ms["ours"] / ms["mediapipe"]
    print(f"{args.video.name}: {n_full} frames; per frame ours {ms['ours']:.2f} ms, "
          f"MediaPipe FaceMesh {ms['mediapipe']:.2f} ms, ratio {ratio:.2f} (target <= 1.0); "
          f"frames with a face: ours {with_face['ours']}, MediaPipe {with_face['mediapipe']}")
    write_result("landmarks_cli", {
        "video": str(args.video.relative_to(FACES)) if args.video.is_relative_to(FACES) else str(args.video),
        "frames": n_full, "short_frames": n_short, "pinned_core": 0, "reference": MEDIAPIPE,
        "ours_ms_per_frame": round(ms["ours"], 3), "mediapipe_ms_per_frame": round(ms["mediapipe"], 3),
        "runs_ms_per_frame": {k: [round(x, 3) for x in v] for k, v in per_frame.items()},
        "ratio": round(ratio, 3), "ratio_met": ratio <= 1.0, "frames_with_a_face": with_face,
        "load_average_1min": round(os.getloadavg()[0], 2),
    })
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
