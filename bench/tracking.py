"""Tracking benchmark (paper section 5.1): accuracy on synthetic ground truth and real videos,
temporal smoothing (jitter and lag), E_flow on/off, and per-frame cost on one thread at 640×480.

`python -m bench.tracking [--quick]` prints the figures and writes bench/results/tracking.json;
`--timing-only` re-measures only the per-frame costs ("synthetic", "whole_step_640x480") into the
existing file, for a moment when the shared machine is quieter.
Times are medians of per-call wall time and of per-call thread CPU time (the latter is what the
work costs when other processes share the cores).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path

import cv2
import numpy as np
from threadpoolctl import threadpool_limits

from bench.common import RESULTS_DIR, machine_info, write_result
from magicmirror.facemodel import load_builtin
from magicmirror.frames import default_camera
from magicmirror.settings import get_settings
from magicmirror.tracking import Tracker, TrackerSettings
from magicmirror.tracking.calibration import (
    blendshapes_from_face_model,
    fit_identity,
    fit_rest_expression,
)
from magicmirror.tracking.flow import albedo_from_frame
from magicmirror.tracking.landmark_sets import interocular
from magicmirror.tracking.signals import WEIGHT_SIGNALS, landmark_signals
from magicmirror.tracking.synthetic import make_sequence, rotation_error_deg

VIDEOS = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "faces" / "videos"
CLIPS = ["liveportrait/d3.mp4", "liveportrait/d18.mp4", "liveportrait/d0.mp4", "liveportrait/d10.mp4",
         "liveportrait/d12.mp4", "liveportrait/d19.mp4", "sadtalker_hdtf/WDA_AlexandriaOcasioCortez_000.mp4",
         "metrical_tracker/wojtek.mp4", "lrs3_spectre_lowres/0Fi83BHQsMA_00002.mp4",
         "mead_spectre/W023_level_2_surprised_010.mp4"]
EXPRESSIVE = ("liveportrait/d3.mp4", "liveportrait/d18.mp4")


def timed(fn, *args):
    w0, c0 = time.perf_counter(), time.thread_time()
    out = fn(*args)
    return out, time.perf_counter() - w0, time.thread_time() - c0


def run(tracker, marks, K, grays=None):
    state, results, wall, cpu = tracker.new_state(), [], [], []
    for i, lm in enumerate(marks):
        (r, state), w, c = timed(tracker.track, state, lm, None if grays is None else grays[i], K)
        results.append(r)
        wall.append(w)
        cpu.append(c)
    return results, np.array(wall) * 1e3, np.array(cpu) * 1e3


def synthetic(model) -> dict:
    seq = make_sequence(model, frames=150, noise_px=1.0, seed=1)
    res, wall, cpu = run(Tracker(model), seq.landmarks, seq.K)
    W = np.array([r.weights for r in res])
    rot = rotation_error_deg(np.array([r.R for r in res]), seq.R)
    active = seq.weights > 0.05
    return {"frames": 150, "noise_px": 1.0, "weights_mae": float(np.abs(W - seq.weights).mean()),
            "weights_mae_on_active": float(np.abs(W - seq.weights)[active].mean()),
            "rotation_error_deg_mean": float(rot.mean()), "rotation_error_deg_max": float(rot.max()),
            "error_iod_mean": float(np.mean([r.error_iod for r in res])),
            "fit_ms_median_wall": float(np.median(wall[5:])), "fit_ms_median_cpu": float(np.median(cpu[5:]))}


def smoothing(model) -> dict:
    """Jitter on a still synthetic face, with landmark noise at MediaPipe's still-face level
    (σ 0.13 px at an IOD of ~78 px: ~0.3 % IOD frame to frame) and at 1 px (which the adaptive
    weight takes for motion); lag of a step (a shape ramped 0 -> 0.8 in 3 frames)."""
    out = {}
    for noise in (0.13, 1.0):
        still = make_sequence(model, frames=80, noise_px=noise, still=True, seed=2)
        res = {}
        for label, mu in (("off", 0.0), ("on", TrackerSettings().mu_sm)):
            W = np.array(
                [r.weights for r in run(Tracker(model, TrackerSettings(mu_sm=mu)), still.landmarks, still.K)[0]]
            )[5:]
            res[label] = {
                "mu_sm": mu,
                "jitter": float(np.abs(np.diff(W, axis=0)).mean()),
                "std": float(W.std(0).mean()),
            }
        res["jitter_reduction"] = 1 - res["on"]["jitter"] / res["off"]["jitter"]
        out[f"noise_{noise}px"] = res
    out["step_lag_frames"] = {s: step_lag(model, s) for s in ("jawOpen", "mouthSmile_L", "eyeBlink_L")}
    out["step_lag_frames_constant_weight"] = {s: step_lag(model, s, TrackerSettings(sm_motion_iod=0.0))
                                             for s in ("jawOpen", "mouthSmile_L", "eyeBlink_L")}
    return out


def step_lag(model, shape: str, smoothed: TrackerSettings | None = None) -> float:
    """Frames by which the smoothed weight's 50 % crossing (settings `smoothed`, default the
    default) trails the unsmoothed one when `shape` steps from 0 to 0.8 within 3 frames on a still
    head (0.3 px landmark noise)."""
    j = model.names.index(shape)
    base = make_sequence(model, frames=60, noise_px=0.0, still=True, seed=3)
    weights = np.zeros((60, len(model.names)))
    weights[:, j] = np.clip((np.arange(60) - 30) / 3.0, 0, 1) * 0.8
    pts = model.landmarks(model.evaluate(weights.astype(np.float32)).astype(np.float64))
    cam = np.einsum("ij,tlj->tli", base.R[0], pts) + base.t[0]
    uv = cam[..., :2] / cam[..., 2:3] * base.K[0, 0] + base.K[:2, 2]
    rng = np.random.default_rng(0)
    marks = np.concatenate([uv + rng.normal(0, 0.3, uv.shape), np.zeros((60, 468, 1))], -1)
    crossings = []
    for settings in (TrackerSettings(mu_sm=0.0), smoothed or TrackerSettings()):
        w = np.array([r.weights[j] for r in run(Tracker(model, settings), marks, base.K)[0]])
        k = int(np.argmax(w >= 0.4))
        crossings.append(k - 1 + (0.4 - w[k - 1]) / (w[k] - w[k - 1]))
    return float(crossings[1] - crossings[0])


def trace_lag(raw: np.ndarray, smooth: np.ndarray) -> float:
    """Delay in frames of the smoothed weight traces against the unsmoothed ones: the shift s
    (0.05-frame grid in [−3, 3], linear interpolation) minimizing Σ ‖smooth(t) − raw(t − s)‖²
    over all shapes; (T, k) arrays. An exponential filter of mean delay 1 frame gives ≈ 1."""
    t = np.arange(len(raw), dtype=float)
    inner = slice(4, len(raw) - 4)
    shifts = np.arange(-3.0, 3.0001, 0.05)
    cost = [sum(np.sum((smooth[inner, j] - np.interp(t[inner] - s, t, raw[:, j])) ** 2)
                for j in range(raw.shape[1])) for s in shifts]
    return float(shifts[int(np.argmin(cost))])


def clip_landmarks(path: Path, max_frames: int, eyes_per_frame: int = 1) -> tuple[list, np.ndarray, list]:
    """Video-mode landmarks (None where no face), the camera, grey frames; eyes re-drawn by the
    iris model, `eyes_per_frame` eyes a frame (perception.tracker)."""
    from magicmirror.media.video import iter_frames
    from magicmirror.perception import VideoFaceTracker, create_landmarker

    follower = VideoFaceTracker(create_landmarker(get_settings().model_dir, threads=1), eyes_per_frame=eyes_per_frame)
    marks, grays = [], []
    for i, _, rgb in iter_frames(path):
        if i >= max_frames:
            break
        faces = follower.process(rgb)
        marks.append(faces[0].landmarks if faces and faces[0].presence >= 0.5 else None)
        grays.append(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
        K = default_camera(rgb.shape[1], rgb.shape[0])
    return marks, K, grays


def real_clip(face, name: str, max_frames: int) -> dict:
    marks, K, grays = clip_landmarks(VIDEOS / name, max_frames)
    found = [m for m in marks if m is not None]
    out = {"frames": len(marks), "frames_with_face": len(found)}
    if len(found) < 10:
        return out
    model = calibrated(face, found, K)
    res, wall, cpu = run(Tracker(model), marks, K)
    ok = [i for i, r in enumerate(res) if not r.lost]
    out.update(error_iod_mean=float(np.mean([res[i].error_iod for i in ok])),
               error_iod_p95=float(np.percentile([res[i].error_iod for i in ok], 95)),
               lost=len(res) - len(ok), fit_ms_median_cpu=float(np.median(cpu[ok])))
    W = np.array([res[i].weights for i in ok])
    lm = np.array([marks[i] for i in ok])
    if name in EXPRESSIVE:
        sig = landmark_signals(lm)
        out["correlation"] = {wn: _corr(W[:, model.names.index(wn)], s * sig[sn])
                              for wn, (sn, s) in WEIGHT_SIGNALS.items()}
        # the first reference for blinks; a smile's lower-lid raise narrows it too (tracking.signals)
        out["eyeBlink_correlation_with_aperture"] = {f"eyeBlink_{s}": _corr(W[:, model.names.index(f"eyeBlink_{s}")],
                                                                            -sig[f"eye_aperture_{s}"]) for s in "LR"}
        out["signal_range"] = {k: [float(v.min()), float(v.max())] for k, v in sig.items()}
        out["eyeBlink_correlation_both_eyes_every_frame"] = both_eyes_blinks(face, name, max_frames)
    out["near_still"] = near_still_jitter(model, marks, K)
    if name == "liveportrait/d18.mp4":
        out["flow"] = flow_on_off(model, marks, K, grays, res[ok[0]])
    return out


def calibrated(face, found: list, K: np.ndarray):
    """Blendshapes of the builtin pack fitted to ~40 of the frames: identity, then resting expression."""
    sample = found[:: max(1, len(found) // 40)]
    identity = fit_identity(face, sample, K)
    return blendshapes_from_face_model(face, identity, fit_rest_expression(face, sample, K, identity))


def both_eyes_blinks(face, name: str, max_frames: int) -> dict:
    """eyeBlink correlations as in real_clip, with both eyes refined on every frame."""
    marks, K, _ = clip_landmarks(VIDEOS / name, max_frames, eyes_per_frame=2)
    found = [m for m in marks if m is not None]
    model = calibrated(face, found, K)
    res = run(Tracker(model), found, K)[0]
    W, sig = np.array([r.weights for r in res]), landmark_signals(np.array(found))
    return {wn: _corr(W[:, model.names.index(wn)], s * sig[sn]) for wn, (sn, s) in WEIGHT_SIGNALS.items()
            if wn.startswith("eyeBlink")}


def _corr(a, b) -> float | None:
    return float(np.corrcoef(a, b)[0, 1]) if a.std() > 1e-9 and b.std() > 1e-9 else None


# the paper's Eq. 9, constant weights (the previous default: mu300), and the motion-adaptive default
SMOOTHING_OPTIONS = {"eq9_mu100": TrackerSettings(mu_sm=100.0, sm_damping=0.0, sm_motion_iod=0.0),
                     "mu100": TrackerSettings(mu_sm=100.0, sm_motion_iod=0.0),
                     "mu300": TrackerSettings(mu_sm=300.0, sm_motion_iod=0.0),
                     "adaptive_mu2000": TrackerSettings(mu_sm=2000.0),
                     "default": TrackerSettings()}


def near_still_jitter(model, marks, K) -> dict:
    """Weight jitter (mean |Δw|) on frames whose landmarks moved < 0.5 % IOD (mean) since the
    previous frame, without smoothing and with each of SMOOTHING_OPTIONS, and the delay each
    adds over the whole clip (trace_lag)."""
    raw = run(Tracker(model, TrackerSettings(mu_sm=0.0)), marks, K)[0]
    ok = [i for i, r in enumerate(raw) if not r.lost]
    still = [i for i in ok[1:] if i - 1 in ok and np.linalg.norm(marks[i][:, :2] - marks[i - 1][:, :2], axis=1).mean()
             < 0.005 * interocular(marks[i][:, :2])]
    if len(still) < 5:
        return {"frames": len(still)}  # too few near-still frames to measure

    def jitter(res):
        return float(np.mean([np.abs(res[i].weights - res[i - 1].weights).mean() for i in still]))

    out = {"frames": len(still), "jitter_off": jitter(raw)}
    W0 = np.array([raw[i].weights for i in ok])
    for label, settings in SMOOTHING_OPTIONS.items():
        res = run(Tracker(model, settings), marks, K)[0]
        out[label] = {"reduction": 1 - jitter(res) / out["jitter_off"],
                      "lag_frames": trace_lag(W0, np.array([res[i].weights for i in ok]))}
    return out


def flow_on_off(model, marks, K, grays, first) -> dict:
    """E_flow with the first tracked frame's grey levels as albedo, against landmarks only."""
    textured = dataclasses.replace(
        model,
        albedo=albedo_from_frame(
            model, first.weights, first.R, first.t, K, grays[marks.index(next(m for m in marks if m is not None))]
        ),
    )
    sig = landmark_signals(np.array([m for m in marks if m is not None]))
    out = {}
    for mu in (0.0, 1.0):
        res, wall, cpu = run(Tracker(textured, TrackerSettings(mu_flow=mu)), marks, K, grays)
        ok = [i for i, r in enumerate(res) if not r.lost]
        W = np.array([res[i].weights for i in ok])
        out[f"mu_flow={mu}"] = {
            "error_iod_mean": float(np.mean([res[i].error_iod for i in ok])),
            "fit_ms_median_cpu": float(np.median(cpu[ok])),
            "correlation": {
                wn: _corr(W[:, model.names.index(wn)], s * sig[sn]) for wn, (sn, s) in WEIGHT_SIGNALS.items()
            },
        }
    return out


STEP_VARIANTS = {"default": (True, 1), "both_eyes_every_frame": (True, 2), "mesh_only": (False, 1)}


def whole_step(face, frames: int = 120, rounds: int = 2) -> dict:
    """Landmarks in video mode (eyes included) + fit, on d12's frames scaled to 640×480, one
    thread, for each of STEP_VARIANTS (iris model on, eyes a frame). Each variant runs the clip
    alone, as one session would (taking turns frame by frame evicts each other's model weights
    from the caches: ~0.6 ms a frame more), and the variants alternate over `rounds` passes so
    that a change in the machine's load falls on all of them."""
    from magicmirror.media.video import iter_frames
    from magicmirror.perception import VideoFaceTracker, create_landmarker

    rgbs = [cv2.resize(rgb, (640, 480)) for i, _, rgb in iter_frames(VIDEOS / "liveportrait/d12.mp4") if i < frames]
    K = default_camera(640, 480)
    followers = {
        k: VideoFaceTracker(create_landmarker(get_settings().model_dir, threads=1, eyes=eyes), eyes_per_frame=n)
        for k, (eyes, n) in STEP_VARIANTS.items()
    }
    marks = [f[0].landmarks if (f := followers["default"].process(rgb)) else None for rgb in rgbs]
    tracker = Tracker(calibrated(face, [m for m in marks if m is not None], K))
    times = {k: [] for k in STEP_VARIANTS}
    for _ in range(rounds):
        for k, follower in followers.items():
            follower.reset()
            state = tracker.new_state()
            for i, rgb in enumerate(rgbs):
                w0, c0 = time.perf_counter(), time.thread_time()
                faces = follower.process(rgb)
                w1, c1 = time.perf_counter(), time.thread_time()
                _, state = tracker.track(state, faces[0].landmarks if faces else None, None, K)
                w2, c2 = time.perf_counter(), time.thread_time()
                if i >= 5:  # the first frames detect the face and warm up
                    times[k].append((w1 - w0, c1 - c0, w2 - w1, c2 - c1, w2 - w0, c2 - c0))
    out = {"frames": len(rgbs), "rounds": rounds, "size": [640, 480],
           "load_average": [round(x, 2) for x in os.getloadavg()]}
    keys = ("landmarks_ms_median_wall", "landmarks_ms_median_cpu", "fit_ms_median_wall", "fit_ms_median_cpu",
            "step_ms_median_wall", "step_ms_median_cpu")
    for k, ts in times.items():
        out[k] = dict(zip(keys, map(float, np.median(np.array(ts), axis=0) * 1e3), strict=True))
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="fewer frames per clip")
    parser.add_argument("--timing-only", action="store_true", help="re-measure only the per-frame costs")
    args = parser.parse_args()
    threadpool_limits(1, user_api="blas")
    face = load_builtin()
    model = blendshapes_from_face_model(face)
    result = {"machine": machine_info(), "settings": dataclasses.asdict(TrackerSettings())}
    result["synthetic"] = synthetic(model)
    print("synthetic", result["synthetic"], flush=True)
    if args.timing_only:
        result["whole_step_640x480"] = whole_step(face)
        print("whole step", result["whole_step_640x480"], flush=True)
        old = json.loads((RESULTS_DIR / "tracking.json").read_text())
        old.pop("machine", None)
        path = write_result("tracking", {**old, **{k: v for k, v in result.items() if k != "machine"}})
        print(f"updated {path}")
        return
    result["smoothing"] = smoothing(model)
    print("smoothing", result["smoothing"], flush=True)
    result["whole_step_640x480"] = whole_step(face)
    print("whole step", result["whole_step_640x480"], flush=True)
    if VIDEOS.is_dir():
        clips = {}
        for name in CLIPS:
            clips[name] = real_clip(face, name, 120 if args.quick else 600)
            print(name, clips[name], flush=True)
        result["videos"] = clips
        errs = [c["error_iod_mean"] for c in clips.values() if "error_iod_mean" in c]
        still = [c["near_still"] for c in clips.values() if "jitter_off" in c.get("near_still", {})]
        result["videos_summary"] = {"error_iod_mean_of_clips": float(np.mean(errs)),
                                    "error_iod_worst_clip": float(np.max(errs))}
        result["smoothing_tradeoff"] = {
            label: {"settings": {"mu_sm": st.mu_sm, "sm_damping": st.sm_damping, "sm_motion_iod": st.sm_motion_iod},
                    "near_still_jitter_reduction_median": float(np.median([c[label]["reduction"] for c in still])),
                    "lag_frames_median": float(np.median([c[label]["lag_frames"] for c in still])),
                    "near_still_jitter_reduction_min": float(np.min([c[label]["reduction"] for c in still])),
                    "lag_frames_max": float(np.max([c[label]["lag_frames"] for c in still])),
                    "clips": len(still)}
            for label, st in SMOOTHING_OPTIONS.items()}
        print("smoothing trade-off on real clips", result["smoothing_tradeoff"])
    path = write_result("tracking", {k: v for k, v in result.items() if k != "machine"})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
