"""Wires the tracking library to the bus: a runtime.Instance whose sessions run TrackingPipeline."""

from __future__ import annotations

import logging
import signal
from functools import lru_cache

import numpy as np
import redis

from magicmirror.errors import MagicMirrorError
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes
from magicmirror.infra.connection import connect, wait_for_redis
from magicmirror.live import bus
from magicmirror.live.ownership import LeaseTiming
from magicmirror.live.pipeline import TrackingPipeline
from magicmirror.live.runtime import Instance, Role
from magicmirror.perception.face import Roi
from services.common.logging import configure_logging
from services.tracking.settings import LiveServiceSettings, live_service_settings

log = logging.getLogger(__name__)


@lru_cache(maxsize=16)
def cached_model(path: str) -> BlendshapeModel:
    """An avatar's blendshapes, loaded once per process (sessions on one avatar share it)."""
    return load_blendshapes(path)


def make_translator(model: BlendshapeModel, settings: LiveServiceSettings):
    """A per-session callable (n, 3) regular vertices, strength -> caricature vertices, or None
    where no trained translator is available (results then say mode REGULAR)."""
    try:
        from magicmirror.translation import Translator
    except ImportError:
        return None
    try:
        translator = Translator.create(model.face_model, threads=settings.threads)
    except MagicMirrorError as exc:  # no trained weights for this face model: regular only
        log.warning("no translator for face model %s (%s); serving regular meshes", model.face_model, exc)
        return None
    if translator.n_vertices != model.b0.shape[0]:
        log.warning("translator for %s expects %d vertices, the avatar has %d; serving regular meshes",
                    model.face_model, translator.n_vertices, model.b0.shape[0])
        return None
    return translator.translate


def warm_up(landmarker) -> None:
    """Run each model once so the session's first frame does not pay for lazy initialisation."""
    blank = np.zeros((256, 256, 3), np.uint8)
    landmarker.find_faces(blank)
    landmarker.landmarks_in_roi(blank, Roi(128.0, 128.0, 200.0, 0.0))


def make_pipeline(info: bus.SessionInfo, r: redis.Redis, settings: LiveServiceSettings) -> TrackingPipeline:
    from magicmirror.perception import VideoFaceTracker, create_landmarker
    from magicmirror.tracking.tracker import Tracker

    model = cached_model(info.blendshapes)
    split = info.translation == "service" or not settings.translate_inline
    translate = None if split else make_translator(model, settings)
    landmarker = create_landmarker(threads=settings.threads)
    warm_up(landmarker)
    return TrackingPipeline(
        model, VideoFaceTracker(landmarker, max_faces=1), Tracker(model),
        translate, info.vertex_encoding, split=split, max_age_ms=settings.max_frame_age_ms,
        checkpoint=bus.load_checkpoint(r, info.session_id))


def main() -> int:
    settings = live_service_settings()
    configure_logging("tracking", settings.log_level)
    url = settings.require_redis_url()
    wait_for_redis(url)
    r = connect(url, decode_responses=False)  # payloads are protobuf bytes
    role = Role("tracking", "in", wants=lambda info: True,
                make_pipeline=lambda info, client: make_pipeline(info, client, settings))
    instance = Instance(r, role, settings.max_sessions, LeaseTiming(lease_s=settings.lease_s),
                        settings.heartbeat_file)
    signal.signal(signal.SIGTERM, lambda *_: instance.stop())
    signal.signal(signal.SIGINT, lambda *_: instance.stop())
    instance.run()
    return 0
