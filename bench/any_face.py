"""Any face drives any avatar: every fixture video drives the fixture avatars of other people.

`python -m bench.any_face [--max-frames N]` prints the figures and writes bench/results/any_face.json.

Now (magicmirror.offline.track): each video is tracked on its driver's own face, the builtin pack
(its smiles lifting the upper lip too) with the driver's identity (40 frames across the video) and
resting expression (the video's first second), so the weights (Apple's 52) do not depend on the
avatar they drive. Before (for contrast): the video tracked
with the avatar's own blendshapes, as the video job did, which reads another person's face shape
as expressions (the issue's permanent scowl). Per video and avatar:
- neutral: the largest per-weight median over the first second (target ≤ 0.15);
- saturated: the largest fraction of frames on which one weight is ≥ 0.95 (target ≤ 5 %);
- on the expressive clips (d3, d18), the correlations of jawOpen, mouthSmile and eyeBlink with
  their landmark signals (tracking.signals; target ≥ 0.8, as bench.tracking measures them).
Avatars: builtin-pack builds (no texture) of the fixture photo sets.

Where a weight is at >= 0.95 on more than 5 % of a video's frames, the JSON lists those frames
(saturated_frames), and LOOKED_AT says what the video shows there (the frames were cut out and
looked at): a real full expression, which the 5 % line cannot tell from an over-fit, or an over-fit.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from bench.common import write_result
from magicmirror.facemodel.arkit import APPLE_NAMES, ArkitMap, to_apple
from magicmirror.frames import default_camera
from magicmirror.offline.track import (
    VideoLandmarks,
    VideoTrackOptions,
    detect_landmarks,
    track_landmarks,
)
from magicmirror.settings import get_settings
from magicmirror.tracking import Tracker
from magicmirror.tracking.signals import WEIGHT_SIGNALS, landmark_signals

FACES = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "faces"
VIDEOS = FACES / "videos"
AVATAR_SETS = ("facegeo_S1_lab", "facegeo_S3_man_phone", "hrn_armie_hammer", "photomaker_scarlett")
SKIP = ("short_hamilton_clip.mp4",)  # an audience of small faces: no one face on every frame
EXPRESSIVE = ("liveportrait/d3.mp4", "liveportrait/d18.mp4")
NEUTRAL_MAX, SATURATED, SATURATED_MAX, CORRELATION_MIN = 0.15, 0.95, 0.05, 0.8
# what the saturated frames show (frames cut from the video and looked at, with the tracked weights
# written on them); "real": a full expression held that long, "over-fit": the weight is not what the face does
LOOKED_AT = {
    "liveportrait/d0.mp4": (
        "real",
        "a broad grin, teeth shown, held from frame 24 to 65 of 78 (mouthSmile "
        "0.9-1.0; unbounded, the fit asks 1.05 of the pack's smile)",
    ),
    "liveportrait/d14.mp4": (
        "real",
        "both eyes closed for long stretches (frames 16-20, 109-112, 133-134, "
        "169-188, 285, 347, 371, 457); the right eye reads only 0.2-0.6 on most of them",
    ),
    "liveportrait/d13.mp4": (
        "real",
        "a toothy smile: mouthSmile at 1.0 (11.9 % of the frames) is fair; so is mouthRollLower at 1.0 "
        "(6.2 %, frames 233-244, 307-310, 328-329: the lower lip rolled in and hidden, lips pressed); "
        "before the driver model's smile lifted the upper lip, mouthShrugUpper beside the smile too "
        "(an over-fit: 10.2 % of the frames, now 1.7 %)",
    ),
    "liveportrait/d9.mp4": (
        "over-fit",
        "a closed, pressed-lip smile read as mouthShrugUpper 1.0 on 8.9 % of the frames while the pack's "
        "smile moved only the corners (unbounded, the fit asked 1.57 of the shrug); with the smile "
        "lifting the upper lip, 1.5 %",
    ),
    "mead_spectre/M030_level_3_angry_016.mp4": (
        "over-fit",
        "talking with the mouth open and rounded (an 'oh', frames 29-31, 42-47, 64-66): the lips do funnel, "
        "but mouthFunnel 1.0 opens it while jawOpen stays at 0.1; its first second is not neutral either "
        "(mouth open wide, then puckered), so part of the opening is calibrated as rest",
    ),
    "lrs3_spectre_lowres/0Fi83BHQsMA_00002.mp4": (
        "over-fit",
        "a profile (about 75° of yaw, 41 frames): the far side's landmarks are guesses (mouthLeft, mouthStretchLeft)",
    ),
    "metrical_tracker/wojtek.mp4": (
        "over-fit",
        "a head turned about 45°: mouthStretchLeft on the far side, "
        "7.8 % of the frames until the tracker faded the edge-on landmarks",
    ),
}


def build_avatars(folder: Path) -> dict[str, object]:
    """Set name -> BlendshapeModel of a builtin build from its photos."""
    from magicmirror.avatar import BuildOptions, build_avatar, read_blendshapes

    models = {}
    for name in AVATAR_SETS:
        photos = sorted(p for p in (FACES / "multiview" / name).iterdir()
                        if p.suffix.lower() in (".png", ".jpg", ".jpeg"))[:6]
        out = folder / name
        build_avatar(
            photos,
            out,
            get_settings().installation(),
            BuildOptions(face_model="builtin", style="none", texture_size=256),
        )
        models[name] = read_blendshapes(out)
    return models


def figures(weights: np.ndarray, lost: np.ndarray, times: np.ndarray) -> dict:
    """(F, 52) Apple weights -> the neutral and saturation figures over the tracked frames."""
    ok = ~lost
    first = ok & (times - times[0] < 1.0)
    medians = np.median(weights[first], axis=0) if first.any() else np.zeros(52)
    saturated = (weights[ok] >= SATURATED).mean(axis=0)
    worst = int(np.argmax(saturated))
    out = {"neutral_median_max": round(float(medians.max()), 4),
           "neutral_worst": APPLE_NAMES[int(np.argmax(medians))],
           "saturated_fraction_max": round(float(saturated.max()), 4),
           "saturated_worst": APPLE_NAMES[worst]}
    if saturated[worst] > SATURATED_MAX:
        out["saturated_frames"] = frame_ranges(np.flatnonzero(ok & (weights[:, worst] >= SATURATED)))
    return out


def frame_ranges(frames: np.ndarray) -> str:
    """Sorted frame indices -> "3-7, 12, 20-24"."""
    runs = np.split(frames, np.flatnonzero(np.diff(frames) > 1) + 1) if len(frames) else []
    return ", ".join(f"{r[0]}-{r[-1]}" if len(r) > 1 else f"{r[0]}" for r in runs)


def correlations(weights: np.ndarray, lost: np.ndarray, marks: list) -> dict:
    ok = np.flatnonzero(~lost)
    signals = landmark_signals(np.array([marks[i] for i in ok]))
    out = {}
    for internal, (signal, sign) in WEIGHT_SIGNALS.items():
        w, s = weights[ok, APPLE_NAMES.index(to_apple(internal))], sign * signals[signal]
        out[to_apple(internal)] = round(float(np.corrcoef(w, s)[0, 1]), 3) if w.std() > 1e-9 else None
    return out


def with_avatar_model(video: VideoLandmarks, model) -> tuple[np.ndarray, np.ndarray]:
    """Before: the video tracked with the avatar's own blendshapes (no calibration)."""
    K = default_camera(*video.size)
    tracker, arkit = Tracker(model), ArkitMap.of(model.names)
    state, weights, lost = tracker.new_state(), [], []
    for lm in video.marks:
        result, state = tracker.track(state, lm, None, K)
        lost.append(result.lost)
        weights.append(np.zeros(52) if result.lost else arkit.weights_to_apple(result.weights))
    return np.array(weights), np.array(lost)


def run_video(path: Path, avatars: dict, max_frames: int) -> dict:
    video = detect_landmarks(path, get_settings().model_dir, max_frames)
    if sum(m is not None for m in video.marks) < 10:
        return {"frames": len(video.marks), "skipped": "fewer than 10 frames with a face"}
    take, _ = track_landmarks(video, VideoTrackOptions())
    times = np.asarray(video.times)
    out = {"frames": take.n_frames, "lost": int(take.lost.sum()),
           "now": figures(take.weights, take.lost, times), "before": {}}
    for name, model in avatars.items():
        w, lost = with_avatar_model(video, model)
        out["before"][name] = figures(w, lost, times)
    rel = str(path.relative_to(VIDEOS))
    if rel in EXPRESSIVE:
        out["correlation_now"] = correlations(take.weights, take.lost, video.marks)
    if rel in LOOKED_AT:
        out["looked_at"] = dict(zip(("verdict", "seen"), LOOKED_AT[rel], strict=True))
    return out


def summarize(per_video: dict) -> dict:
    done = {k: v for k, v in per_video.items() if "now" in v}
    now_neutral = max(v["now"]["neutral_median_max"] for v in done.values())
    now_saturated = max(v["now"]["saturated_fraction_max"] for v in done.values())
    before = [b for v in done.values() for b in v["before"].values()]
    corr = [c for v in done.values() for c in v.get("correlation_now", {}).values() if c is not None]
    over = {k: v.get("looked_at", {}).get("verdict", "not looked at") for k, v in done.items()
            if v["now"]["saturated_fraction_max"] > SATURATED_MAX}
    return {
        "videos": len(done), "avatars": len(AVATAR_SETS), "pairs": len(done) * len(AVATAR_SETS),
        "now": {"neutral_median_max": now_neutral, "saturated_fraction_max": now_saturated,
                "pairs_meeting_both": sum(v["now"]["neutral_median_max"] <= NEUTRAL_MAX and
                                          v["now"]["saturated_fraction_max"] <= SATURATED_MAX
                                          for v in done.values()) * len(AVATAR_SETS),
                "correlation_min": min(corr) if corr else None,
                "saturated_over_max": {"videos": len(over), "real": sorted(k for k, v in over.items() if v == "real"),
                                       "not_real": sorted(k for k, v in over.items() if v != "real")}},
        "before": {"neutral_median_max": max(b["neutral_median_max"] for b in before),
                   "saturated_fraction_max": max(b["saturated_fraction_max"] for b in before),
                   "pairs_meeting_both": sum(b["neutral_median_max"] <= NEUTRAL_MAX and
                                             b["saturated_fraction_max"] <= SATURATED_MAX for b in before)},
        "targets": {"neutral_median_max": NEUTRAL_MAX, "saturated_fraction_max": SATURATED_MAX,
                    "correlation_min": CORRELATION_MIN},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-frames", type=int, default=600, help="frames per video (from its start)")
    args = parser.parse_args()
    if not VIDEOS.is_dir():
        raise SystemExit(f"fixtures not found at {FACES}")
    load0, t0 = os.getloadavg()[0], time.time()
    with threadpool_limits(1, user_api="blas"), tempfile.TemporaryDirectory() as tmp:
        avatars = build_avatars(Path(tmp))
        per_video = {}
        for path in sorted(VIDEOS.rglob("*.mp4")):
            if path.name in SKIP:
                continue
            per_video[str(path.relative_to(VIDEOS))] = result = run_video(path, avatars, args.max_frames)
            print(path.name, result.get("now"), result.get("correlation_now", ""), flush=True)
    summary = summarize(per_video)
    print(summary)
    path = write_result("any_face", {"summary": summary, "per_video": per_video, "max_frames": args.max_frames,
                                     "load_average_1min": [round(load0, 2), round(os.getloadavg()[0], 2)],
                                     "seconds": round(time.time() - t0, 1)})
    print(f"-> {path}")


if __name__ == "__main__":
    main()
