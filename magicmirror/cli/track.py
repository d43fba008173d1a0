"""`magicmirror track VIDEO --avatar DIR|builtin --out weights.json [--csv] [--overlay]`.

Per frame of a video: landmarks (perception, video mode), then pose and ARKit-named blendshape
weights (magicmirror.tracking). `--avatar builtin` tracks with the builtin face model, its identity
fitted to the video's own frames (for videos of people without an avatar).
"""

from __future__ import annotations

import csv
import json
import math
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes
from magicmirror.tracking import FrameResult, Tracker, TrackerSettings, default_camera
from magicmirror.tracking.landmark_sets import N_LANDMARKS

MIN_PRESENCE = 0.5
CALIBRATION_FRAMES = 40


@dataclass
class Avatar:
    model: BlendshapeModel | None  # None: builtin, identity fitted to the video
    focal_ratio: float | None      # focal / image width from the avatar's photo cameras
    label: str


def load_avatar(arg: str) -> Avatar:
    """An avatar folder (blendshapes.npz + avatar.json) or "builtin"; InputError when unusable."""
    if arg == "builtin":
        return Avatar(None, None, "builtin")
    folder = Path(arg)
    if not folder.is_dir():
        raise InputError(f"--avatar {arg}: not a folder (an avatar folder or 'builtin')")
    summary = folder / "avatar.json"
    if not summary.is_file():
        raise InputError(f"--avatar {arg}: no avatar.json (is this an avatar folder?)")
    try:
        doc = json.loads(summary.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{summary} is not valid JSON: {exc}") from exc
    try:
        model = load_blendshapes(folder / "blendshapes.npz")
    except zipfile.BadZipFile as exc:  # a damaged .npz is a damaged zip archive
        raise InputError(f"{folder / 'blendshapes.npz'} is corrupt: {exc}") from exc
    if len(model.landmark_triangles) != N_LANDMARKS:
        raise InputError(f"{folder}: blendshapes.npz locates {len(model.landmark_triangles)} landmarks, "
                         f"the tracker needs MediaPipe's {N_LANDMARKS}")
    return Avatar(model, _focal_ratio(doc), str(folder))


def _focal_ratio(doc: dict) -> float | None:
    ratios = []
    for view in doc.get("views", []) if isinstance(doc, dict) else []:
        try:
            cam = view["camera"]
            ratios.append(float(cam["K"][0][0]) / float(cam["width"]))
        except (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError):
            continue
    ratios = [r for r in ratios if math.isfinite(r) and r > 0]
    return float(np.median(ratios)) if ratios else None


def detect_landmarks(video: Path, max_frames: int | None) -> tuple[list, list, tuple[int, int]]:
    """-> (times, landmarks (468, 3) or None per frame, (width, height))."""
    from magicmirror.media.video import iter_frames
    from magicmirror.perception import VideoFaceTracker, create_landmarker

    follower = VideoFaceTracker(create_landmarker(threads=1))
    times, marks, size = [], [], (0, 0)
    for index, t, rgb in iter_frames(video):
        if max_frames is not None and index >= max_frames:
            break
        faces = follower.process(rgb)
        face = faces[0] if faces else None
        if face is not None and face.presence < MIN_PRESENCE:
            follower.reset()
            face = None
        times.append(t)
        marks.append(None if face is None else face.landmarks)
        size = (rgb.shape[1], rgb.shape[0])
    return times, marks, size


def calibrated_builtin(marks: list, K: np.ndarray, settings: TrackerSettings) -> BlendshapeModel:
    from magicmirror.facemodel import load_builtin
    from magicmirror.tracking.calibration import (
        blendshapes_from_face_model,
        fit_identity,
        fit_rest_expression,
    )

    face = load_builtin()
    found = [m for m in marks if m is not None]
    sample = found[:: max(1, len(found) // CALIBRATION_FRAMES)]
    if not sample:
        return blendshapes_from_face_model(face)
    beta = fit_identity(face, sample, K, settings=settings)
    return blendshapes_from_face_model(face, beta, fit_rest_expression(face, sample, K, beta, settings=settings))


def euler_deg(R: np.ndarray) -> tuple[float, float, float]:
    """Yaw (about Y), pitch (X), roll (Z) in degrees of the head relative to a frontal pose,
    for display (docs/conventions.md): R = diag(1, −1, −1)·Ry(yaw)·Rx(pitch)·Rz(roll)."""
    H = np.diag([1.0, -1.0, -1.0]) @ R
    yaw = math.atan2(H[0, 2], H[2, 2])
    pitch = math.asin(max(-1.0, min(1.0, -H[1, 2])))
    roll = math.atan2(H[1, 0], H[1, 1])
    return math.degrees(yaw), math.degrees(pitch), math.degrees(roll)


def frame_record(index: int, t: float, r: FrameResult) -> dict:
    if r.lost:
        return {"index": index, "time": round(t, 4), "lost": True, "quality": r.quality,
                "pose": None, "weights": None, "error_iod": None}
    return {"index": index, "time": round(t, 4), "lost": False, "quality": r.quality,
            "pose": {"rotation": np.round(r.R, 6).tolist(), "translation": np.round(r.t, 4).tolist()},
            "weights": np.round(r.weights, 4).tolist(), "error_iod": round(r.error_iod, 5)}


def write_csv(path: Path, names, records: list[dict]) -> None:
    with path.open("w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["index", "time", "lost", "quality", "error_iod", "yaw_deg", "pitch_deg",
                      "roll_deg", "tx_cm", "ty_cm", "tz_cm", *names])
        for rec in records:
            row = [rec["index"], rec["time"], int(rec["lost"]), rec["quality"]]
            if rec["lost"]:
                out.writerow(row + [""] * (7 + len(names)))
                continue
            pose = rec["pose"]
            angles = euler_deg(np.asarray(pose["rotation"]))
            out.writerow(row + [rec["error_iod"], *(round(a, 3) for a in angles),
                                *pose["translation"], *rec["weights"]])


def write_overlay(video: Path, out: Path, marks: list, results: list, names, fps: float) -> None:
    """The video with detected (green) and fitted (red) landmarks and the strongest weights."""
    from magicmirror.media.video import iter_frames

    writer = None
    try:
        for index, _, rgb in iter_frames(video):
            if index >= len(results):
                break
            if writer is None:
                writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"mp4v"), fps or 25.0,
                                         (rgb.shape[1], rgb.shape[0]))
                if not writer.isOpened():
                    raise InputError(f"--overlay {out}: cannot write an mp4 there")
            writer.write(cv2.cvtColor(_draw(rgb, marks[index], results[index], names), cv2.COLOR_RGB2BGR))
    finally:
        if writer is not None:
            writer.release()


def _draw(rgb: np.ndarray, lm, r: FrameResult, names) -> np.ndarray:
    img = rgb.copy()
    if lm is not None:
        for x, y in lm[:, :2].astype(int):
            cv2.circle(img, (int(x), int(y)), 1, (0, 255, 0), -1)
    if r.lost:
        cv2.putText(img, "lost", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 0, 0), 2)
        return img
    for x, y in r.landmarks_2d.astype(int):
        cv2.circle(img, (int(x), int(y)), 1, (255, 0, 0), -1)
    top = np.argsort(-r.weights)[:5]
    for line, j in enumerate(j for j in top if r.weights[j] > 0.05):
        cv2.putText(img, f"{names[j]} {r.weights[j]:.2f}", (10, 25 + 22 * line),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 0), 2)
    return img


def _run(args) -> int:
    from threadpoolctl import threadpool_limits

    from magicmirror.media.video import open_video

    # the tracker's matrix products are small: BLAS threads only contend (10-100x slower under load)
    threadpool_limits(1, user_api="blas")
    video = Path(args.video)
    info = open_video(video)
    avatar = load_avatar(args.avatar)
    settings = TrackerSettings(mu_flow=0.0, mu_spa=args.mu_spa, mu_sm=args.mu_sm)
    times, marks, (w, h) = detect_landmarks(video, args.max_frames)
    focal = args.focal or (avatar.focal_ratio * w if avatar.focal_ratio else None)
    K = default_camera(w, h, focal)
    model = avatar.model or calibrated_builtin(marks, K, settings)
    tracker = Tracker(model, settings)
    state, results = tracker.new_state(), []
    for lm in marks:
        result, state = tracker.track(state, lm, None, K)
        results.append(result)
    records = [frame_record(i, t, r) for i, (t, r) in enumerate(zip(times, results, strict=True))]
    errs = [r.error_iod for r in results if not r.lost]
    doc = {"fps": info.fps, "names": list(model.names), "avatar": avatar.label,
           "camera": {"K": K.tolist(), "width": w, "height": h},
           "summary": {"frames": len(results), "lost": len(results) - len(errs),
                       "mean_error_iod": round(float(np.mean(errs)), 5) if errs else None},
           "frames": records}
    Path(args.out).write_text(json.dumps(doc) + "\n")
    if args.csv:
        write_csv(Path(args.csv), model.names, records)
    if args.overlay:
        write_overlay(video, Path(args.overlay), marks, results, model.names, info.fps)
    print(f"{len(results)} frames, {doc['summary']['lost']} lost, mean error "
          f"{doc['summary']['mean_error_iod']} IOD -> {args.out}", file=sys.stderr)
    if not errs:
        raise InputError(f"{video}: no face found in any of its {len(results)} frames "
                         f"({args.out} lists them all as lost)")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("track", help="per-frame pose and ARKit blendshape weights from a video")
    p.add_argument("video")
    p.add_argument("--avatar", required=True, help="avatar folder, or 'builtin' (identity fitted to the video)")
    p.add_argument("--out", required=True, help="weights JSON")
    p.add_argument("--csv", help="also write the frames as CSV")
    p.add_argument("--overlay", help="also write an MP4 with the landmarks and weights drawn")
    p.add_argument("--focal", type=float, help="camera focal length in pixels (default: from the "
                   "avatar's cameras, else the frame width)")
    p.add_argument("--max-frames", type=int)
    d = TrackerSettings()
    p.add_argument("--mu-spa", type=float, default=d.mu_spa, help="sparsity weight μ_spa (Eq. 8)")
    p.add_argument("--mu-sm", type=float, default=d.mu_sm, help="temporal smoothing weight μ_sm (Eq. 9)")
    p.set_defaults(func=_run)
