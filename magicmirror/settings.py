"""The library side of the settings tree (pydantic-settings, environment prefix MM_): what the
command line, and through the services every build, reads from the environment.

Nothing is read at import time: the CLI calls `get_settings()` when a command runs; the services
build their own settings (services/common/settings.py, subclasses of this one) at start-up and
pass what the library needs (model_dir, IctFiles, an Installation) explicitly.
Every variable is in docs/settings.md; tests/unit/test_settings.py keeps that table and these
fields the same.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

if TYPE_CHECKING:
    from magicmirror.avatar.build import Installation
    from magicmirror.facemodel.library import IctFiles

REPO = Path(__file__).resolve().parents[1]


def _default_cache() -> Path:
    return Path.home() / ".cache" / "magicmirror"


class Settings(BaseSettings):
    """Where the installation's files are, a photo's pixel limit, static modeling's λ_reg."""

    model_config = SettingsConfigDict(env_prefix="MM_", extra="ignore", populate_by_name=True)

    cache_dir: Path = Field(default_factory=_default_cache,
                            description="model files, built face-model packs, trained translator weights")
    ict_path: Path = Field(REPO.parent / "shared/models/ict-facekit-light/ict_facekit_light.npz",
                           description="the ICT-FaceKit Light .npz (face model 'ict'); absent: builtin only")
    max_photo_pixels: int = Field(40_000_000, validation_alias="MM_LIMIT_MAX_PHOTO_PIXELS",
                                  description="pixels per photo, from its header before any pixel is "
                                              "decoded (decompression bombs): uploads, builds, the CLI")
    reconstruction_lambda_reg: float = Field(0.02, description="static modeling Eq. 2 λ_reg (per working px²)")

    @property
    def model_dir(self) -> Path:
        return self.cache_dir / "models"

    def ict_files(self) -> IctFiles:
        """The ICT-FaceKit source (MM_ICT_PATH) and its built pack (MM_CACHE_DIR/packs/ict.npz)."""
        from magicmirror.facemodel.library import IctFiles  # settings stay light to import

        return IctFiles(source=Path(self.ict_path), pack=Path(self.cache_dir) / "packs" / "ict.npz")

    def installation(self) -> Installation:
        """What an avatar build reads from this installation (magicmirror.avatar.build)."""
        from magicmirror.avatar.build import Installation

        return Installation(model_dir=self.model_dir, cache_dir=Path(self.cache_dir), ict=self.ict_files(),
                            max_photo_pixels=self.max_photo_pixels, lambda_reg=self.reconstruction_lambda_reg)


@lru_cache
def get_settings() -> Settings:
    return Settings()
