"""Service settings (pydantic-settings, environment prefix MM_), one class per service.

Nothing is read at import time: each service calls its cached getter (`gateway_settings()`,
`worker_settings()`) when it starts, and tests build the classes directly. Unsafe defaults (the
development key, made per data folder) are refused unless MM_ENV=development.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.platform.private_files import private_secret
from services.platform.tenants import DEV_TENANT, parse_api_keys


class CommonSettings(BaseSettings):
    """Settings every service reads."""

    model_config = SettingsConfigDict(env_prefix="MM_", extra="ignore", populate_by_name=True)

    env: str = Field("development", description="development | production")
    data_dir: Path = Field(Path("var/data"), description="artifacts, uploads, embedded Redis files")
    redis_url: str | None = Field(None, validation_alias="REDIS_URL",
                                  description="external Redis; unset: the launcher embeds one")
    live_redis_url: str | None = Field(
        None, validation_alias="LIVE_REDIS_URL",
        description="Redis for the live session streams (camera frames, results: ephemeral, so "
                    "they stay out of the job store's persistence); unset: REDIS_URL, or with "
                    "neither set the launcher embeds a memory-only one")
    log_level: str = "INFO"
    queue_name: str = "static"
    visibility_timeout_s: float = Field(30.0, description="a silent worker's job is reclaimed after this")
    max_attempts: int = Field(3, description="attempts per job before it fails for good")
    job_retention_s: int = Field(30 * 86400, description="finished jobs and their events are kept this long")

    @property
    def storage_dir(self) -> Path:
        return self.data_dir / "store"

    @property
    def redis_dir(self) -> Path:
        return self.data_dir / "redis"

    @property
    def live_redis_dir(self) -> Path:
        """The memory-only live-bus Redis's folder: its config and log, no data."""
        return self.data_dir / "redis-live"

    def require_redis_url(self) -> str:
        if not self.redis_url:
            raise RuntimeError("REDIS_URL is not set (start the services with `python -m services.launcher`)")
        return self.redis_url

    def require_live_redis_url(self) -> str:
        return self.live_redis_url or self.require_redis_url()


class Limits(BaseSettings):
    """Input limits, enforced by the gateway before anything is stored or enqueued."""

    model_config = SettingsConfigDict(env_prefix="MM_LIMIT_", extra="ignore")

    min_photos: int = 2
    max_photos: int = 12
    max_photo_bytes: int = 15_000_000
    max_photo_pixels: int = 40_000_000
    max_video_bytes: int = 200_000_000
    max_video_seconds: float = 60.0
    max_video_pixels: int = 1920 * 1088
    requests_per_minute: int = 600
    auth_failures_per_minute: int = Field(20, description="failed key checks per client address "
                                          "before 429 (0: unlimited)")


class GatewaySettings(CommonSettings):
    host: str = "127.0.0.1"
    port: int = 8000
    api_keys: str | None = Field(None, description="key1:tenantA,key2:tenantB")
    web_dist: Path = Field(Path(__file__).resolve().parents[2] / "clients/web/dist",
                           description="built browser client served at /")
    limits: Limits = Field(default_factory=Limits)

    @model_validator(mode="after")
    def _keys_are_safe(self) -> GatewaySettings:
        parse_api_keys(self.api_keys, self.env)  # raises for an unsafe or malformed set
        return self

    @property
    def dev_key_path(self) -> Path:
        return self.data_dir / "dev-api-key"

    def key_map(self) -> dict[str, str]:
        """{key: tenant}: MM_API_KEYS, or in development without it the data folder's own random
        key (made, 0600, on the first run; tenant "dev")."""
        keys = parse_api_keys(self.api_keys, self.env)
        if not keys:
            self.data_dir.mkdir(parents=True, exist_ok=True, mode=0o700)
            keys = {private_secret(self.dev_key_path): DEV_TENANT}
        return keys


class WorkerSettings(CommonSettings):
    consumer: str | None = Field(None, description="consumer name; default host-pid")
    poll_block_ms: int = 1000
    heartbeat_s: float | None = Field(None, description="default: a third of the visibility timeout")
    heartbeat_file: Path | None = Field(None, description="touched every loop (liveness probe)")
    keep_uploads: bool = Field(False, description="keep a job's uploaded photos or video after it "
                               "succeeds (default: deleted then; MM_KEEP_UPLOADS=1 keeps them)")


@lru_cache
def gateway_settings() -> GatewaySettings:
    return GatewaySettings()


@lru_cache
def worker_settings() -> WorkerSettings:
    return WorkerSettings()
