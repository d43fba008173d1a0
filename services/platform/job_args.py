"""Each job kind's arguments, typed, with the one set of defaults the gateway and the workers share.

A job stores its arguments as JSON (Job.args); the gateway builds them with these models and the
worker reads them back with the same models, so a default lives here and nowhere else.
"""

from __future__ import annotations

import secrets

from pydantic import BaseModel, Field

from magicmirror.avatar.build import BuildOptions

# The texture style when none is asked for: the library's own (BuildOptions, `magicmirror avatar build`).
DEFAULT_STYLE = BuildOptions.style
MAX_SEED = 2**31 - 1


class AvatarBuildArgs(BaseModel):
    """avatar.build: the uploaded photos' storage keys and the build options. style "random"
    without a seed gets a random one, recorded here, so the job can be repeated exactly."""

    photos: list[str]
    reference: str | None = Field(None, description="storage key of the style=reference image")
    style: str = DEFAULT_STYLE
    seed: int | None = Field(None, ge=0, le=MAX_SEED)
    face_model: str = "builtin"
    texture_size: int = BuildOptions.texture_size
    shape_style: str | None = None

    def with_seed(self) -> AvatarBuildArgs:
        """These arguments with the seed the build will use: the one given, else a fresh random
        one for style "random", else 0 (the other styles ignore it)."""
        if self.seed is not None:
            return self
        return self.model_copy(update={"seed": secrets.randbelow(MAX_SEED + 1) if self.style == "random" else 0})


class VideoTranslateArgs(BaseModel):
    """video.translate: the uploaded video's storage key, its avatar, the probed rate and length,
    and where the driver's neutral second starts."""

    video: str
    avatar_id: str
    fps: float
    frames: int
    calibrate_at: float = Field(0.0, ge=0.0)
