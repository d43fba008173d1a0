"""One settings object for the library's command-line and the services (environment prefix MM_)."""

from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


def _default_cache() -> Path:
    return Path.home() / ".cache" / "magicmirror"


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="MM_", extra="ignore")

    env: str = Field("development", description="development | production")
    cache_dir: Path = Field(default_factory=_default_cache, description="model files, built packs")
    data_dir: Path = Field(Path("var/data"), description="avatars, jobs, embedded Redis files")
    port: int = 8000
    host: str = "127.0.0.1"
    redis_url: str | None = Field(None, validation_alias="REDIS_URL")
    ict_path: Path = Path(__file__).resolve().parents[1].parent / "shared/models/ict-facekit-light/ict_facekit_light.npz"
    max_image_pixels: int = 40_000_000
    max_upload_bytes: int = 25_000_000
    reconstruction_lambda_reg: float = Field(0.02, description="static modeling Eq. 2 λ_reg (per working px²)")

    @property
    def model_dir(self) -> Path:
        return self.cache_dir / "models"


@lru_cache
def get_settings() -> Settings:
    return Settings()
