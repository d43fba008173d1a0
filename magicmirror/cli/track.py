"""`magicmirror track VIDEO --out weights.json [--avatar DIR] [--csv] [--overlay] [--calibrate-at S]
[--vmc HOST:PORT]`, and `magicmirror track TAKE.json --vmc HOST:PORT` (replay).

The tracking is magicmirror.offline.track (the video job runs the same): landmarks in video mode,
the driver's own identity and resting expression calibrated on a neutral second, then per-frame
pose and Apple's 52 ARKit weights, written in the one take format (formats.take).
"""

from __future__ import annotations

import argparse
import json
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes
from magicmirror.offline.track import avatar_focal_ratio
from magicmirror.settings import get_settings
from magicmirror.tracking import FrameResult, TrackerSettings
from magicmirror.tracking.landmark_sets import N_LANDMARKS


@dataclass
class Avatar:
    model: BlendshapeModel         # checked to be usable; the tracking uses the driver's own model
    focal_ratio: float | None      # focal / image width from the avatar's photo cameras
    label: str


def load_avatar(arg: str) -> Avatar | None:
    """An avatar folder (blendshapes.npz + avatar.json) or "builtin"; InputError when unusable."""
    if arg == "builtin":
        return None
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
    return Avatar(model, avatar_focal_ratio(doc), str(folder))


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
    from magicmirror.formats import take as takes
    from magicmirror.media.video import open_video
    from magicmirror.offline.track import VideoTrackOptions, track_video

    video = Path(args.video)
    if video.suffix.lower() in (".json", ".csv"):  # a take to replay
        if not args.vmc:
            raise InputError(f"{video} is a take: give --vmc HOST:PORT to replay it (tracking needs a video)")
        return _replay(takes.read_take(video), args.vmc)
    if not args.out:
        raise InputError("--out weights.json is required when tracking a video")
    info = open_video(video)
    avatar = load_avatar(args.avatar) if args.avatar else None
    options = VideoTrackOptions(calibrate_at_s=args.calibrate_at, calibration_s=args.calibration_seconds,
                                focal_px=args.focal, focal_ratio=avatar.focal_ratio if avatar else None,
                                max_frames=args.max_frames,
                                settings=TrackerSettings(mu_spa=args.mu_spa, mu_sm=args.mu_sm))
    take, marks, results = track_video(video, get_settings().model_dir, options)
    if avatar is not None:
        take.meta["avatar"] = avatar.label
    takes.write_json(take, Path(args.out))
    if args.csv:
        takes.write_csv(take, Path(args.csv))
    if args.overlay:
        from magicmirror.facemodel.arkit import NAMES

        write_overlay(video, Path(args.overlay), marks.marks, results, NAMES, info.fps)
    summary = take.meta["summary"]
    print(f"{summary['frames']} frames, {summary['lost']} lost, mean error {summary['mean_error_iod']} IOD "
          f"-> {args.out}", file=sys.stderr)
    if take.lost.all():
        raise InputError(f"{video}: no face found in any of its {take.n_frames} frames "
                         f"({args.out} lists them all as lost)")
    if args.vmc:
        return _replay(take, args.vmc)
    return 0


def _replay(take, target: str) -> int:
    from magicmirror.cli.vmc_out import VmcSender, replay
    from magicmirror.formats.vmc import parse_target

    host, port = parse_target(target)
    with VmcSender(host, port) as sender:
        sent = replay(take, sender)
    print(f"{sent} frames sent over VMC to {host}:{port}", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("track", help="per-frame pose and ARKit blendshape weights from a video "
                              "(or a take replayed over VMC)")
    p.add_argument("video", help="a video; or a take (.json/.csv) to replay with --vmc")
    p.add_argument("--avatar", help="avatar folder: its cameras' focal length (the tracked model is always "
                   "the driver's own, calibrated on the neutral window); 'builtin' for none")
    p.add_argument("--out", help="the take (weights JSON, formats.take)")
    p.add_argument("--csv", help="also write the frames as CSV")
    p.add_argument("--overlay", help="also write an MP4 with the landmarks and weights drawn")
    p.add_argument("--focal", type=float, help="camera focal length in pixels (default: from the "
                   "avatar's cameras, else the frame width)")
    p.add_argument("--max-frames", type=int)
    p.add_argument("--calibrate-at", type=float, default=0.0, metavar="SECONDS",
                   help="start of a second of neutral face: the driver's identity and resting expression")
    p.add_argument("--calibration-seconds", type=float, default=1.0, help=argparse.SUPPRESS)
    p.add_argument("--vmc", metavar="HOST:PORT", help="also send the take over VMC (OSC/UDP; port 39539 "
                   "by default) at its frame rate")
    d = TrackerSettings()
    p.add_argument("--mu-spa", type=float, default=d.mu_spa, help="sparsity weight μ_spa (Eq. 8)")
    p.add_argument("--mu-sm", type=float, default=d.mu_sm, help="temporal smoothing weight μ_sm (Eq. 9)")
    p.set_defaults(func=_run)
