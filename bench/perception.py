"""Perception benchmark: detection, landmark, eye and video-mode times at 640×480 on one thread, landmark
accuracy on 68-point ground truth, and tracking on every fixture video.

`python -m bench.perception` prints the figures and writes bench/results/perception.json. Times are
medians over >= 200 runs with LiteRT and OpenCV on one thread. Video mode uses a real talking-head
clip (liveportrait d10, 448 frames) scaled to 480×480 and padded to 640×480; "decode included"
reads the same frames back from an MP4 written at 640×480. The machine line and the load average
say how busy the cores were; p10_* figures are the 10th percentiles.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from bench.common import median_ms, write_result
from magicmirror.settings import get_settings

FACES = Path(__file__).resolve().parents[1].parent / "shared/fixtures/faces"
CLIP = FACES / "videos/liveportrait/d10.mp4"
# Multiple small faces in an audience: reported, but no face is reliably visible on every frame.
ROBUSTNESS_ONLY = ("short_hamilton_clip.mp4",)


def _to_640x480(rgb: np.ndarray) -> np.ndarray:
    h, w = rgb.shape[:2]
    scale = 480 / h
    small = cv2.resize(rgb, (round(w * scale), 480), interpolation=cv2.INTER_AREA)[:, :640]
    pad = 640 - small.shape[1]
    return cv2.copyMakeBorder(small, 0, 0, pad // 2, pad - pad // 2, cv2.BORDER_CONSTANT, value=(0, 0, 0))


def _frames_640x480(limit: int) -> list[np.ndarray]:
    from magicmirror.media import iter_frames

    return [_to_640x480(rgb) for i, _, rgb in iter_frames(CLIP) if i < limit]


def _median_over(times: list[float]) -> float:
    return float(np.median(times) * 1e3)


def _p10_ms(fn, runs: int) -> float:
    """10th-percentile ms of fn(): what a quiet machine gives when others share the cores."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.percentile(times, 10) * 1e3)


def timing(landmarker, frames: list[np.ndarray], runs: int) -> dict:
    """Medians in ms: detector, landmark ROI, raw model invokes, and video mode per frame."""
    from magicmirror.perception import VideoFaceTracker
    from magicmirror.perception.face import roi_from_landmarks

    frame = frames[0]
    short, full = landmarker.detectors
    face = landmarker.detect(frame)[0]
    roi = roi_from_landmarks(face.landmarks)
    out = {
        "detection_ms": median_ms(lambda: short.detect(frame), runs),
        "detection_full_range_ms": median_ms(lambda: full.detect(frame), runs),
        "landmark_ms": median_ms(lambda: landmarker.landmarks_in_roi(frame, roi), runs),
        "detection_model_invoke_ms": median_ms(short._interp.invoke, runs),
        "landmark_model_invoke_ms": median_ms(landmarker._interp.invoke, runs),
        "still_image_detect_ms": median_ms(lambda: landmarker.detect(frame), max(runs // 4, 50)),
    }
    if landmarker.eyes is not None:  # the iris model on one eye (video mode runs one a frame)
        out["eye_ms"] = median_ms(lambda: landmarker.eyes.eye(frame, face.landmarks, "R"), runs)
        out["eye_model_invoke_ms"] = median_ms(landmarker.eyes._interp.invoke, runs)
    out["p10_detection_ms"] = _p10_ms(lambda: short.detect(frame), runs)
    out["p10_landmark_ms"] = _p10_ms(lambda: landmarker.landmarks_in_roi(frame, roi), runs)
    tracker = VideoFaceTracker(landmarker)
    per_frame = []
    for _ in range(max(1, -(-runs // len(frames)))):
        for f in frames:
            t0 = time.perf_counter()
            tracker.process(f)
            per_frame.append(time.perf_counter() - t0)
    out["video_frame_ms_decode_excluded"] = _median_over(per_frame)
    out["p10_video_frame_ms_decode_excluded"] = float(np.percentile(per_frame, 10) * 1e3)
    out["video_frames_timed"] = len(per_frame)
    out["video_detections_run"] = tracker.detections_run
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "clip640x480.mp4"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (640, 480))
        for f in frames:
            writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
        writer.release()
        included = _decode_included(landmarker, path, runs)
        out["video_frame_ms_decode_included"] = _median_over(included)
        out["p10_video_frame_ms_decode_included"] = float(np.percentile(included, 10) * 1e3)
    return out


def _decode_included(landmarker, path: Path, runs: int) -> list[float]:
    """Seconds per frame for OpenCV's read + BGR->RGB + tracker.process, over >= runs frames."""
    from magicmirror.perception import VideoFaceTracker

    times: list[float] = []
    while len(times) < runs:
        tracker = VideoFaceTracker(landmarker)
        cap = cv2.VideoCapture(str(path))
        while True:
            t0 = time.perf_counter()
            ok, bgr = cap.read()
            if not ok:
                break
            tracker.process(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
            times.append(time.perf_counter() - t0)
        cap.release()
    return times


def still_face_motion(landmarker, astronaut: np.ndarray, frames: int = 100) -> float:
    """Mean frame-to-frame landmark motion / inter-ocular distance on a still face under sensor
    noise (astronaut, σ = 3 grey levels per frame)."""
    from magicmirror.perception import VideoFaceTracker

    rng = np.random.default_rng(0)
    tracker = VideoFaceTracker(landmarker)
    seq = []
    for _ in range(frames):
        noisy = np.clip(astronaut + rng.normal(0, 3, astronaut.shape), 0, 255).astype(np.uint8)
        seq.append(tracker.process(noisy)[0].landmarks)
    return _motion(seq)


def _motion(seq: list[np.ndarray]) -> float:
    steps = [np.linalg.norm(b[:, :2] - a[:, :2], axis=1).mean() / np.linalg.norm(b[263, :2] - b[33, :2])
             for a, b in zip(seq, seq[1:], strict=False)]
    return float(np.mean(steps)) if steps else float("nan")


def _stillest(steps: list[float], window: int = 15) -> float | None:
    """Least mean motion over any `window` consecutive frame-to-frame steps (the stillest moment
    of a real video: an upper bound on the tracker's jitter, since the face may still move)."""
    a = np.asarray(steps, float)
    if len(a) < window:
        return None
    means = np.convolve(a, np.ones(window) / window, mode="valid")
    means = means[np.isfinite(means)]
    return round(float(means.min()), 5) if means.size else None


def tracking_on_videos(landmarker) -> dict:
    """Per fixture video: frames decoded, frames with a tracked face, detector runs, and the mean ms
    of tracker.process per frame (first-frame detection included; OpenCV's decoder threads run
    alongside, which slows it on 1080p clips on a 2-core machine)."""
    from magicmirror.media import iter_frames
    from magicmirror.perception import VideoFaceTracker

    out = {}
    for path in sorted((FACES / "videos").glob("*/*.mp4")):
        tracker = VideoFaceTracker(landmarker)
        n = with_face = 0
        seconds = 0.0
        steps: list[float] = []  # frame-to-frame motion / IOD of the main face (nan across a gap)
        previous = None
        for _, _, rgb in iter_frames(path):
            t0 = time.perf_counter()
            faces = tracker.process(rgb)
            seconds += time.perf_counter() - t0
            n += 1
            with_face += bool(faces)
            current = faces[0].landmarks if faces else None
            steps.append(_motion([previous, current]) if previous is not None and current is not None
                         else float("nan"))
            previous = current
        out[f"{path.parent.name}/{path.name}"] = {
            "frames": n, "frames_with_face": with_face, "detections_run": tracker.detections_run,
            "ms_per_frame_mean": round(seconds / max(n, 1) * 1e3, 2), "robustness_only": path.name in ROBUSTNESS_ONLY,
            "size": f"{rgb.shape[1]}x{rgb.shape[0]}" if n else "",
            "stillest_window_motion_iod": _stillest(steps),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=300, help="timed runs per figure (>= 200)")
    parser.add_argument("--skip-videos", action="store_true", help="skip tracking every fixture video")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    from skimage import data

    from bench.perception_accuracy import accuracy_report
    from magicmirror.perception import create_landmarker

    landmarker = create_landmarker(get_settings().model_dir, threads=1)
    result: dict = {"threads": 1, "runs": args.runs, "frame_size": "640x480",
                    "load_average_at_start": [round(x, 2) for x in os.getloadavg()],
                    "note": "medians; p10_* is the 10th percentile, nearer a quiet machine's time "
                            "when other jobs share the cores"}
    result["timing"] = {k: round(v, 3) if isinstance(v, float) else v
                        for k, v in timing(landmarker, _frames_640x480(300), args.runs).items()}
    for k, v in result["timing"].items():
        print(f"{k:>34}: {v}")
    result["still_face_motion_iod"] = round(still_face_motion(landmarker, data.astronaut()), 5)
    print(f"{'still-face motion / IOD':>34}: {result['still_face_motion_iod'] * 100:.2f}%")
    result["accuracy"] = accuracy_report(landmarker)
    for name, r in result["accuracy"].items():
        print(f"{name:>34}: {r['faces']} faces, {r['missed']} missed, NME/IOD {r['nme_iod'] * 100:.2f}%")
    if not args.skip_videos:
        videos = tracking_on_videos(landmarker)
        result["videos"] = videos
        kept = [v["frames_with_face"] == v["frames"] for v in videos.values() if not v["robustness_only"]]
        result["videos_face_on_every_frame"] = f"{sum(kept)}/{len(kept)}"
        for name, v in videos.items():
            print(f"{name:>48}: {v['frames_with_face']}/{v['frames']} frames with a face, "
                  f"{v['detections_run']} detections, {v['ms_per_frame_mean']} ms/frame")
        print(f"face kept on every frame: {result['videos_face_on_every_frame']} videos")
        stillest = [v["stillest_window_motion_iod"] for v in videos.values()
                    if v["stillest_window_motion_iod"] is not None and not v["robustness_only"]]
        result["videos_stillest_window_motion_iod_median"] = round(float(np.median(stillest)), 5)
        print(f"stillest 15-frame window, median over videos: motion / IOD "
              f"{result['videos_stillest_window_motion_iod_median'] * 100:.2f}%")
    print(f"wrote {write_result('perception', result)}")


if __name__ == "__main__":
    main()
