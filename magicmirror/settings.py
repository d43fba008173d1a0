"""One settings object for the library's command-line and the services (environment prefix MM_)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from magicmirror.facemodel.library import IctFiles

if TYPE_CHECKING:
    from magicmirror.avatar.build import Installation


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

    def installation(self) -> Installation:
        """What an avatar build reads from this installation (magicmirror.avatar.build)."""
        from magicmirror.avatar.build import Installation

        return Installation(model_dir=self.model_dir, cache_dir=Path(self.cache_dir), ict=self.ict_files(),
                            max_image_pixels=self.max_image_pixels, lambda_reg=self.reconstruction_lambda_reg)

    def ict_files(self) -> IctFiles:
        """The ICT-FaceKit source (MM_ICT_PATH) and its built pack (MM_CACHE_DIR/packs/ict.npz)."""
        return IctFiles(source=Path(self.ict_path), pack=Path(self.cache_dir) / "packs" / "ict.npz")


@lru_cache
def get_settings() -> Settings:
    return Settings()
