"""The one video orchestrator: a face video -> a take (formats.take), for `magicmirror track` and
the worker's video job alike, so the same video gives the same weights on both paths.

Per frame: video-mode landmarks (perception), then pose and weights (tracking.Tracker). The model
tracked is the driver's own: the builtin pack with the identity of the person in the video (fitted
to 40 of its frames, spread over the video) and their resting expression, fitted over a neutral
window (the first second, or the one the user names: `--calibrate-at`, the job's `calibrate_at`). So the
driver's neutral face gives near-zero weights,
and the weights (Apple's 52) drive anyone's avatar, not just the avatar of the person filmed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel
from magicmirror.formats.take import Take, from_tracking
from magicmirror.frames import default_camera
from magicmirror.tracking import Tracker, TrackerSettings

MIN_PRESENCE = 0.5
MIN_CALIBRATION_FRAMES = 5
REST_QUANTILE = 0.5  # the window is neutral by contract: its median is the driver's resting face
REST_ROUNDS = 3      # the lasso shrinks each estimate of the rest: three rounds leave ≤ 0.1 of it
IDENTITY_FRAMES = 40
SMILE_LIP_LIFT = 0.5  # the driver model's smiles lift the upper lip too (tracking.calibration.smile_with_lip_lift)

Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class VideoTrackOptions:
    """calibrate_at_s, calibration_s: the driver's neutral window (s); focal_px (else focal_ratio ×
    width, else the width); max_frames: stop early; settings: the tracker's Eq. 10 weights."""

    calibrate_at_s: float = 0.0
    calibration_s: float = 1.0
    focal_px: float | None = None
    focal_ratio: float | None = None
    max_frames: int | None = None
    settings: TrackerSettings = field(default_factory=TrackerSettings)


@dataclass
class VideoLandmarks:
    """times (F,) s; marks: (468, 3) px landmarks or None per frame; size (width, height); fps."""

    times: list[float]
    marks: list[np.ndarray | None]
    size: tuple[int, int]
    fps: float


def avatar_focal_ratio(doc: dict) -> float | None:
    """focal / image width, the median over an avatar.json's photo cameras (None without any)."""
    ratios = []
    for view in doc.get("views", []) if isinstance(doc, dict) else []:
        try:
            cam = view["camera"]
            ratios.append(float(cam["K"][0][0]) / float(cam["width"]))
        except (KeyError, TypeError, ValueError, IndexError, ZeroDivisionError):
            continue
    ratios = [r for r in ratios if math.isfinite(r) and r > 0]
    return float(np.median(ratios)) if ratios else None


def detect_landmarks(video: Path, model_dir: Path, max_frames: int | None = None, progress: Progress | None = None
                     ) -> VideoLandmarks:
    """Video-mode landmarks of every frame (the face tracker resets when presence drops); the
    perception models from model_dir."""
    from magicmirror.media.video import iter_frames, open_video
    from magicmirror.perception import VideoFaceTracker, create_landmarker

    info = open_video(video)
    follower = VideoFaceTracker(create_landmarker(model_dir, threads=1), max_faces=1)
    out = VideoLandmarks([], [], (0, 0), info.fps if info.fps > 0 else 30.0)
    for index, t, rgb in iter_frames(video):
        if max_frames is not None and index >= max_frames:
            break
        faces = follower.process(rgb)
        face = faces[0] if faces else None
        if face is not None and face.presence < MIN_PRESENCE:
            follower.reset()
            face = None
        out.times.append(t)
        out.marks.append(None if face is None else face.landmarks)
        out.size = (rgb.shape[1], rgb.shape[0])
        if progress is not None and index % 10 == 0:
            progress("landmarks", index / max(info.frame_count, index + 1))
    if not out.times:
        raise InputError(f"{video}: no frame decodes")
    return out


def calibration_frames(video: VideoLandmarks, at_s: float, span_s: float) -> list[np.ndarray]:
    """The landmarks of the neutral window [at_s, at_s + span_s); where it holds fewer than
    MIN_CALIBRATION_FRAMES faces, the first faces from at_s on (a face found late)."""
    found = [(t, m) for t, m in zip(video.times, video.marks, strict=True) if m is not None]
    window = [m for t, m in found if at_s <= t < at_s + span_s]
    if len(window) >= MIN_CALIBRATION_FRAMES:
        return window
    later = [m for t, m in found if t >= at_s] or [m for _, m in found]
    return later[: max(MIN_CALIBRATION_FRAMES, round(span_s * video.fps))]


def calibrate_driver(frames: list[np.ndarray], K: np.ndarray, settings: TrackerSettings,
                     identity_frames: list[np.ndarray] | None = None) -> BlendshapeModel:
    """The builtin pack with the driver's identity (fitted to `identity_frames`, else `frames`) and
    resting expression (the median of the neutral `frames`' weights, REST_ROUNDS rounds), its smiles
    lifting the upper lip as well (SMILE_LIP_LIFT)."""
    from magicmirror.facemodel import load_builtin
    from magicmirror.tracking.calibration import (
        blendshapes_from_face_model,
        fit_identity,
        fit_rest_expression,
    )

    face = load_builtin()
    if not frames:
        return blendshapes_from_face_model(face, smile_lip_lift=SMILE_LIP_LIFT)
    beta = fit_identity(face, identity_frames or frames, K, settings=settings, smile_lip_lift=SMILE_LIP_LIFT)
    rest = fit_rest_expression(face, frames, K, beta, quantile=REST_QUANTILE, settings=settings,
                               rounds=REST_ROUNDS, smile_lip_lift=SMILE_LIP_LIFT)
    return blendshapes_from_face_model(face, beta, rest, SMILE_LIP_LIFT)


def identity_sample(video: VideoLandmarks, count: int = IDENTITY_FRAMES) -> list[np.ndarray]:
    """`count` faces spread over the whole video: more head poses pin the identity down better
    than one neutral second (offline, every frame is at hand)."""
    found = [m for m in video.marks if m is not None]
    return found[:: max(1, len(found) // count)]


def track_landmarks(video: VideoLandmarks, options: VideoTrackOptions, progress: Progress | None = None
                    ) -> tuple[Take, list]:
    """(the take, tracking.FrameResult per frame) of detected landmarks; every frame lost (take.lost)
    where no frame has a face: the caller says so."""
    w, h = video.size
    K = default_camera(w, h, options.focal_px or (options.focal_ratio * w if options.focal_ratio else None))
    calibration = calibration_frames(video, options.calibrate_at_s, options.calibration_s)
    with threadpool_limits(1, user_api="blas"):
        model = calibrate_driver(calibration, K, options.settings, identity_sample(video))
    tracker = Tracker(model, options.settings)
    state, results = tracker.new_state(), []
    # the tracker's matrix products are small: BLAS threads only contend (10-100x slower under load)
    with threadpool_limits(1, user_api="blas"):
        for i, lm in enumerate(video.marks):
            result, state = tracker.track(state, lm, None, K)
            results.append(result)
            if progress is not None and i % 10 == 0:
                progress("tracking", i / len(video.marks))
    errors = [r.error_iod for r in results if not r.lost]
    meta = {"camera": {"K": K.tolist(), "width": w, "height": h},
            "calibration": {"at_s": options.calibrate_at_s, "span_s": options.calibration_s,
                            "frames": len(calibration)},
            "summary": {"frames": len(results), "lost": len(results) - len(errors),
                        "mean_error_iod": round(float(np.mean(errors)), 5) if errors else None}}
    take = from_tracking(video.fps, video.times, [r.weights for r in results], [r.R for r in results],
                         [r.t for r in results], model.names, quality=[r.quality for r in results],
                         error_iod=[r.error_iod for r in results], meta=meta)
    return take, results


def track_video(path: Path, model_dir: Path, options: VideoTrackOptions | None = None, progress: Progress | None = None
                ) -> tuple[Take, VideoLandmarks, list]:
    """A video file -> (take, its landmarks, tracking results): what both the CLI and the video job run;
    the perception models from model_dir."""
    options = options or VideoTrackOptions()
    video = detect_landmarks(Path(path), model_dir, options.max_frames, progress)
    take, results = track_landmarks(video, options, progress)
    return take, video, results
