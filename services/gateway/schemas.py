"""Response bodies of the REST API (the OpenAPI schema is generated from these)."""

from __future__ import annotations

from pydantic import BaseModel, Field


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
    state: str = Field(description="building | ready | failed")
    face_model: str
    style: str | None = None
    created_at: float
    assets: list[str] = Field(default_factory=list, description="at /v1/avatars/{id}/assets/{name}")
    blendshape_names: list[str] = Field(default_factory=list)
    job_id: str | None = None
    error: str | None = None


class AvatarList(BaseModel):
    avatars: list[AvatarView]


class PhotoCheck(BaseModel):
    face_found: bool
    faces: int
    yaw_deg: float | None = Field(None, description="+ turned towards the subject's left")
    pitch_deg: float | None = Field(None, description="+ chin up")
    message: str
