"""`magicmirror live --camera INDEX|FILE --vmc HOST:PORT`: a desktop tracker, webcam or video in,
VMC out (like OpenSeeFace for VSeeFace; docs/vmc.md).

Per frame: video-mode landmarks, pose and Apple's 52 weights (offline.driver.CalibratingTracker:
the driver is calibrated over the first second; press Enter to calibrate again while holding a
neutral face), then one VMC bundle. A video file plays at its own frame rate, like a camera.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from magicmirror.errors import InputError
from magicmirror.settings import get_settings


def camera_frames(source: str) -> tuple[Iterator[tuple[float, np.ndarray]], bool]:
    """(frames as (time_s, RGB), is_file): a webcam by index, else a video file."""
    import cv2

    if source.isdigit():
        cap = cv2.VideoCapture(int(source))
        if not cap.isOpened():
            raise InputError(f"--camera {source}: no camera with that index opens")

        def webcam() -> Iterator[tuple[float, np.ndarray]]:
            start = time.monotonic()
            try:
                while True:
                    ok, frame = cap.read()
                    if not ok:
                        return
                    yield time.monotonic() - start, cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
            finally:
                cap.release()
        return webcam(), False
    from magicmirror.media.video import iter_frames, open_video

    if not Path(source).is_file():
        raise InputError(f"--camera {source}: neither a camera index nor a video file")
    open_video(source)
    return ((t, rgb) for _, t, rgb in iter_frames(source)), True


def _enter_recalibrates(driver) -> None:
    if not sys.stdin or not sys.stdin.isatty():
        return

    def listen() -> None:
        for _ in sys.stdin:
            driver.calibrate()
            print("calibrating: hold a neutral face for a second", file=sys.stderr)
    threading.Thread(target=listen, daemon=True).start()


def run(args: argparse.Namespace) -> int:
    from magicmirror.cli.vmc_out import VmcSender
    from magicmirror.formats.vmc import parse_target
    from magicmirror.frames import default_camera
    from magicmirror.offline.driver import CalibratingTracker
    from magicmirror.perception import VideoFaceTracker, create_landmarker

    host, port = parse_target(args.vmc)
    frames, is_file = camera_frames(args.camera)
    follower = VideoFaceTracker(create_landmarker(get_settings().model_dir, threads=1), max_faces=1)
    driver, start, count, lost = None, time.monotonic(), 0, 0
    with VmcSender(host, port) as sender:
        for t, rgb in frames:
            if args.max_frames is not None and count >= args.max_frames:
                break
            if is_file and not args.fast:  # a file plays like a camera: at its own frame rate
                time.sleep(max(0.0, start + t - time.monotonic()))
            if driver is None:
                driver = CalibratingTracker(default_camera(rgb.shape[1], rgb.shape[0]))
                _enter_recalibrates(driver)
            faces = follower.process(rgb)
            result, weights = driver.track(t, faces[0].landmarks if faces else None)
            count += 1
            if weights is None:
                lost += 1
                continue
            sender.send(weights, result.R)
        sent = sender.frames
    print(f"{count} frames, {lost} without a face, {sent} sent over VMC to {host}:{port}", file=sys.stderr)
    if count == 0:
        raise InputError(f"--camera {args.camera}: no frame read")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("live", help="desktop tracker: webcam or video in, VMC (OSC/UDP) out")
    p.add_argument("--camera", required=True, metavar="INDEX|FILE", help="webcam index (0) or a video file")
    p.add_argument("--vmc", required=True, metavar="HOST:PORT", help="VMC receiver (VSeeFace, Warudo, VNyan; "
                   "port 39539 by default)")
    p.add_argument("--max-frames", type=int, help="stop after this many frames")
    p.add_argument("--fast", action="store_true", help="a video file as fast as it tracks, not at its frame rate")
    p.set_defaults(func=run)
