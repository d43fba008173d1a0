"""Response bodies of the REST API (the OpenAPI schema is generated from these)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field

from magicmirror.translation.smoothing import MAX_STRENGTH


class AvatarCreated(BaseModel):
    avatar_id: str
    job_id: str


class JobCreated(BaseModel):
    job_id: str


class JobView(BaseModel):
    job_id: str
    kind: str = Field(description="avatar.build | video.translate | canary")
    state: str = Field(description="queued | running | done | failed")
    stage: str = Field(description="the step running now, e.g. 'texture'")
    progress: float = Field(description="0..1 of the whole job")
    error: str | None = Field(None, description="why the job failed (or why the last attempt did)")
    attempts: int
    avatar_id: str | None = None
    assets: list[str] = Field(default_factory=list, description="outputs, at /v1/jobs/{id}/assets/{name}")
    created_at: float = Field(description="Unix time, seconds")
    updated_at: float
    started_at: float | None = Field(None, description="first picked up by a worker")
    finished_at: float | None = None


class JobList(BaseModel):
    jobs: list[JobView]


class AvatarView(BaseModel):
    avatar_id: str
    name: str | None = Field(None, description="a display name the owner chose (PATCH to change)")
    state: str = Field(description="building | ready | failed")
    face_model: str
    style: str | None = None
    created_at: float
    assets: list[str] = Field(default_factory=list, description="at /v1/avatars/{id}/assets/{name}")
    blendshape_names: list[str] = Field(default_factory=list)
    job_id: str | None = None
    error: str | None = None


class AvatarPatch(BaseModel):
    """The fields of an avatar its owner may change."""

    model_config = {"extra": "forbid"}
    name: str | None = Field(None, max_length=80, description="display name; empty or null clears it")


class Limits(BaseModel):
    """What this deployment accepts (the MM_LIMIT_* settings), for clients to check before sending."""

    min_photos: int
    max_photos: int
    max_photo_bytes: int
    max_photo_pixels: int
    max_video_bytes: int
    max_video_seconds: float
    max_video_pixels: int
    requests_per_minute: int


class AvatarList(BaseModel):
    avatars: list[AvatarView]


class PhotoCheck(BaseModel):
    face_found: bool
    faces: int
    yaw_deg: float | None = Field(None, description="+ turned towards the subject's left")
    pitch_deg: float | None = Field(None, description="+ chin up")
    message: str


# ---- a recorded take (POST /v1/avatars/{id}/animation): `magicmirror track --out`'s weights.json ----

MAX_TAKE_FRAMES = 9000     # 5 minutes at 30 fps
MAX_TAKE_BYTES = 16_000_000
Weight = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


Row3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class TakePose(BaseModel):
    rotation: list[Row3] = Field(min_length=3, max_length=3,
                                 description="3×3, model frame -> OpenCV camera (tracking's R)")
    translation: Row3 | None = Field(None, description="cm, camera frame (animated relative to the take's median)")


class TakeFrame(BaseModel):
    index: int | None = None
    time: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] | None = Field(
        None, description="seconds from the take's start; without it, index / fps")
    lost: bool = Field(False, description="no face: the frame holds the last tracked pose and weights")
    weights: list[Weight] | None = Field(None, description="one per `names`, in [0, 1]; null when lost")
    pose: TakePose | None = None


class TakeIn(BaseModel):
    """A recorded take as `magicmirror track --out` writes it (fields it adds are ignored)."""

    format: Literal["magicmirror.take"] | None = Field(None, description="formats.take's header (optional)")
    version: Annotated[int, Field(ge=1, le=1)] | None = None
    fps: Annotated[float, Field(gt=0.0, le=240.0)] = 30.0
    names: list[str] = Field(min_length=1, max_length=64, description="ARKit blendshape names of `weights`: "
                             "Apple's 52 (eyeBlinkLeft, browInnerUp, ...); the older eyeBlink_L spellings are read too")
    frames: list[TakeFrame] = Field(min_length=1, description=f"at most {MAX_TAKE_FRAMES}")
    rig: Literal["caricature", "regular"] = Field(
        "caricature", description="which of the avatar's GLBs plays the take (caricature.glb falls "
                                  "back to regular.glb when the avatar has none)")
    shape_style: str | None = Field(
        None, pattern=r"^[a-z_]{1,40}$",
        description="caricature shape style (`magicmirror styles`: classic, long_face, ...): the avatar's rig is "
                    "translated again in it; omitted: caricature.glb as the avatar was built")
    strength: Annotated[float, Field(ge=0.0, le=MAX_STRENGTH)] = Field(
        1.0, description="caricature exaggeration, as the live slider's: regular + strength × "
                         "(caricature − regular) for the rig's shape and targets; 1 is caricature.glb")


class LiveTicket(BaseModel):
    """Opens one live WebSocket: `/v1/avatars/{id}/live?ticket=<ticket>`, once, within expires_in_s."""

    ticket: str = Field(description="32 hex characters; spent by the first WebSocket that uses it")
    expires_in_s: int
