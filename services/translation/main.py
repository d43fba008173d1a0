"""Wires the translation library to the bus: a runtime.Instance whose sessions run
TranslationPipeline on the tracking service's `tracked` stream."""

from __future__ import annotations

import signal

import redis

from magicmirror.errors import InputError
from magicmirror.infra.connection import connect, wait_for_redis
from magicmirror.live import bus
from magicmirror.live.ownership import LeaseTiming
from magicmirror.live.pipeline import TranslationPipeline
from magicmirror.live.runtime import Instance, Role
from services.common.logging import configure_logging
from services.tracking.main import cached_model, make_translator
from services.tracking.settings import LiveServiceSettings, live_service_settings


def make_pipeline(info: bus.SessionInfo, r: redis.Redis, settings: LiveServiceSettings) -> TranslationPipeline:
    model = cached_model(info.blendshapes)
    translate = make_translator(model, settings)
    if translate is None:
        raise InputError(f"no trained translator for face model {model.face_model!r}")
    return TranslationPipeline(translate, info.vertex_encoding, max_age_ms=settings.max_frame_age_ms)


def main() -> int:
    settings = live_service_settings()
    configure_logging("translation", settings.log_level)
    url = settings.require_redis_url()
    wait_for_redis(url)
    r = connect(url, decode_responses=False)
    role = Role("translation", "tracked", wants=lambda info: info.translation == "service",
                make_pipeline=lambda info, client: make_pipeline(info, client, settings))
    instance = Instance(r, role, settings.max_sessions, LeaseTiming(lease_s=settings.lease_s),
                        settings.heartbeat_file)
    signal.signal(signal.SIGTERM, lambda *_: instance.stop())
    signal.signal(signal.SIGINT, lambda *_: instance.stop())
    instance.run()
    return 0
