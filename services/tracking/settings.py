"""Settings of the live services (tracking and translation), environment prefix MM_."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field

from services.common.settings import CommonSettings


class LiveServiceSettings(CommonSettings):
    max_sessions: int = Field(8, description="sessions one instance owns at most")
    threads: int = Field(1, description="inference threads per model (LiteRT, ONNX Runtime)")
    heartbeat_file: Path | None = Field(None, description="touched every loop (liveness probe)")
    lease_s: float = Field(1.0, description="a dead instance's sessions move after about this")
    max_frame_age_ms: float = Field(250.0, description="older frames are dropped, not processed")
    translate_inline: bool = Field(True, description="tracking also translates (sessions whose "
                                   "translation is 'inline'); see docs/architecture-live.md")


@lru_cache
def live_service_settings() -> LiveServiceSettings:
    return LiveServiceSettings()
