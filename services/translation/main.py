"""Wires the translation library to the bus: a runtime.Instance whose sessions run
TranslationPipeline on the tracking service's `tracked` stream."""

from __future__ import annotations

import redis

from magicmirror.errors import InputError
from magicmirror.live.pipeline import TranslationPipeline
from services.common.live_service import serve
from services.common.logging import configure_logging
from services.common.settings import LiveServiceSettings, live_service_settings
from services.platform import bus
from services.platform.runtime import Role
from services.tracking.main import cached_model, make_translator


def make_pipeline(info: bus.SessionInfo, r: redis.Redis, settings: LiveServiceSettings) -> TranslationPipeline:
    model = cached_model(info.blendshapes)
    translate = make_translator(model, settings)
    if translate is None:
        raise InputError(f"no trained translator for face model {model.face_model!r}")
    return TranslationPipeline(translate, info.vertex_encoding, max_age_ms=settings.max_frame_age_ms)


def main() -> int:
    settings = live_service_settings()
    configure_logging("translation", settings.log_level)
    role = Role("translation", "tracked", wants=lambda info: info.translation == "service",
                make_pipeline=lambda info, client: make_pipeline(info, client, settings))
    return serve(role, settings)
