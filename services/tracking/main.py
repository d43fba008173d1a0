"""Wires the tracking library to the bus: a runtime.Instance whose sessions run TrackingPipeline."""

from __future__ import annotations

import logging
import queue
import threading
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np
import redis

from magicmirror.errors import MagicMirrorError
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes
from magicmirror.live.pipeline import TrackingPipeline
from magicmirror.perception.face import Roi
from services.common.live_service import serve
from services.common.logging import configure_logging
from services.common.settings import LiveServiceSettings, live_service_settings
from services.platform import bus
from services.platform.runtime import Role

log = logging.getLogger(__name__)


@lru_cache(maxsize=16)
def cached_model(path: str) -> BlendshapeModel:
    """An avatar's blendshapes, loaded once per process (sessions on one avatar share it)."""
    return load_blendshapes(path)


@lru_cache(maxsize=16)
def cached_tracker(path: str):
    """A Tracker holds only per-model constants, so sessions on one avatar share one."""
    from magicmirror.tracking.tracker import Tracker

    return Tracker(cached_model(path))


class LandmarkerPool:
    """Warm landmarkers kept ready, so a new or taken-over session does not wait for model
    loading (measured 0.7–1.2 s on the busy 2-core machine, a third of the 3 s takeover budget).
    take() hands out a ready one and builds its replacement on a background thread."""

    def __init__(self, model_dir: Path, threads: int, spares: int = 1) -> None:
        self.model_dir = model_dir
        self.threads = threads
        self._ready: queue.SimpleQueue = queue.SimpleQueue()
        for _ in range(spares):
            self._ready.put(self._build())

    def _build(self):
        from magicmirror.perception import create_landmarker

        landmarker = create_landmarker(self.model_dir, threads=self.threads)
        warm_up(landmarker)
        return landmarker

    def take(self):
        try:
            landmarker = self._ready.get_nowait()
        except queue.Empty:
            return self._build()
        threading.Thread(target=lambda: self._ready.put(self._build()), daemon=True).start()
        return landmarker


def make_translator(model: BlendshapeModel, settings: LiveServiceSettings):
    """A per-session callable (n, 3) regular vertices, strength, shape style ("": the default) ->
    caricature vertices, or None where no trained translator is available (results then say mode
    REGULAR). A style change takes effect on the next frame (the translator recomputes its offset)."""
    from magicmirror.translation import Translator
    from magicmirror.translation.serving import weights_dir_for

    try:
        weights = weights_dir_for(model.face_model, settings.cache_dir)  # ICT's are trained into the cache
        translator = Translator.create(model.face_model, weights, threads=settings.threads, neutral=model.b0)
    except MagicMirrorError as exc:  # no trained weights for this face model: regular only
        log.warning("no translator for face model %s (%s); serving regular meshes", model.face_model, exc)
        return None
    if translator.n_vertices != model.b0.shape[0]:
        log.warning("translator for %s expects %d vertices, the avatar has %d; serving regular meshes",
                    model.face_model, translator.n_vertices, model.b0.shape[0])
        return None
    default, refused = translator.shape_style, set()

    def translate(vertices: np.ndarray, strength: float, shape_style: str = "") -> np.ndarray:
        wanted = shape_style or default
        if wanted is not None and wanted != translator.shape_style and wanted not in refused:
            try:
                translator.set_shape_style(wanted)
            except MagicMirrorError as exc:  # weights without styles.npz: keep the current caricature
                refused.add(wanted)
                log.warning("shape style %s refused: %s", wanted, exc)
        return translator.translate(vertices, strength)

    return translate


def warm_up(landmarker) -> None:
    """Run each model once so the session's first frame does not pay for lazy initialisation."""
    blank = np.zeros((256, 256, 3), np.uint8)
    landmarker.find_faces(blank)
    landmarker.landmarks_in_roi(blank, Roi(128.0, 128.0, 200.0, 0.0))


def warm_up_tracking() -> None:
    """Track one synthetic frame (the builtin face, frontal, 50 cm away) so the tracker's compiled
    kernels are loaded before the first session: the first track() in a process measured 0.7 s,
    the next ones 2-10 ms, and a taken-over session must not pay that inside its 3 s."""
    from magicmirror.facemodel.library import builtin_blendshapes
    from magicmirror.frames import default_camera
    from magicmirror.tracking.tracker import Tracker

    model = builtin_blendshapes()
    camera = default_camera(512, 512)
    cam = model.landmarks(model.b0) * np.array([1.0, -1.0, -1.0]) + np.array([0.0, 0.0, 50.0])
    uv = cam[:, :2] / cam[:, 2:] * camera[0, 0] + camera[:2, 2]
    tracker = Tracker(model)
    tracker.track(tracker.new_state(), np.c_[uv, np.zeros(len(uv))].astype(np.float32), None, camera)


def warm_up_translation(settings: LiveServiceSettings) -> None:
    """Load the builtin face model's translator once (its ONNX sessions are cached per process),
    so the first session this instance takes over does not wait for them: bench.failover's
    first kills, each onto a fresh instance, took 2.0-2.5 s against 1.4 s once warm."""
    from magicmirror.facemodel.library import builtin_blendshapes

    make_translator(builtin_blendshapes(), settings)


def make_pipeline(info: bus.SessionInfo, r: redis.Redis, settings: LiveServiceSettings,
                  landmarkers: LandmarkerPool) -> TrackingPipeline:
    from magicmirror.perception import VideoFaceTracker

    model = cached_model(info.blendshapes)
    split = info.translation == "service" or not settings.translate_inline
    translate = None if split else make_translator(model, settings)
    return TrackingPipeline(
        model, VideoFaceTracker(landmarkers.take(), max_faces=1), cached_tracker(info.blendshapes),
        translate, info.vertex_encoding, split=split, max_age_ms=settings.max_frame_age_ms,
        checkpoint=bus.load_checkpoint(r, info.session_id))


def main() -> int:
    # OpenCV's own pool splits each warpAffine of a crop over both cores: 0.4-1.5 ms a frame of
    # extra CPU on other threads for sub-millisecond work, which the sessions' threads share better.
    cv2.setNumThreads(1)
    settings = live_service_settings()
    configure_logging("tracking", settings.log_level)
    landmarkers = LandmarkerPool(settings.model_dir, settings.threads)
    warm_up_tracking()
    if settings.translate_inline:
        warm_up_translation(settings)
    role = Role("tracking", "in", wants=lambda info: True,
                make_pipeline=lambda info, client: make_pipeline(info, client, settings, landmarkers))
    return serve(role, settings)
