"""Avatars: create from photos (a build job), list, read, download assets, delete."""

from __future__ import annotations

import re
from typing import Annotated

from fastapi import APIRouter, File, Form, Request, UploadFile
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse

from magicmirror.media.images import decode_image
from services.common.settings import GatewaySettings
from services.gateway.assets import asset_response
from services.gateway.deps import ServicesDep, TenantDep
from services.gateway.errors import NotFound, TooLarge, Unprocessable
from services.gateway.schemas import (
    AvatarCreated,
    AvatarList,
    AvatarPatch,
    AvatarView,
    JobList,
    JobView,
)
from services.gateway.uploads import read_upload, safe_suffix
from services.platform.avatars import Avatar
from services.platform.job_args import DEFAULT_STYLE, MAX_SEED, AvatarBuildArgs
from services.platform.jobs import Job
from services.platform.layout import avatar_prefix, job_prefix, upload_prefix

router = APIRouter(prefix="/v1/avatars", tags=["avatars"])

TEXTURE_SIZES = (256, 512, 1024, 2048, 4096)
# The gateway only checks that a photo decodes and is big enough: it decodes at most this long a
# side (a 40-Mpx JPEG at 1/8 scale), the worker decodes what the build uses.
VALIDATION_SIDE = 1024


def style_names() -> list[str]:
    """Styles a client may ask for: none, random, the named ones, and "reference" (with an
    uploaded `reference` image whose look the texture takes on)."""
    from magicmirror.texture.style_spec import NAMED_STYLES

    return ["none", "random", *NAMED_STYLES, "reference"]


def face_models(settings: GatewaySettings) -> list[str]:
    """Face models this installation can build with: builtin always, ICT-FaceKit when present."""
    return ["builtin"] + (["ict"] if settings.ict_files().present() else [])


def _check_shape_style(shape_style: str) -> None:
    from magicmirror.translation.styles import style_names as shape_style_names

    if shape_style and shape_style not in shape_style_names():
        raise Unprocessable(f"shape_style: {shape_style[:40]!r} is not one of {', '.join(shape_style_names())}")


def _check_options(settings: GatewaySettings, style: str, face_model: str, texture_size: int) -> None:
    if not re.fullmatch(r"[A-Za-z0-9_-]{1,40}", style) or style not in style_names():
        raise Unprocessable(f"style: {style[:40]!r} is not one of {', '.join(style_names())}")
    if face_model not in face_models(settings):
        raise Unprocessable(f"face_model: {face_model[:40]!r} is not available here; use one of "
                            f"{', '.join(face_models(settings))}")
    if texture_size not in TEXTURE_SIZES:
        raise Unprocessable(f"texture_size: use one of {', '.join(map(str, TEXTURE_SIZES))}")


def _validated_reference(services: ServicesDep, style: str, reference: UploadFile | None
                         ) -> tuple[str, bytes] | None:
    """(stored name, bytes) of the style reference image; 422 when it is missing or unusable."""
    if style != "reference":
        if reference is not None:
            raise Unprocessable("reference: send a reference image only with style=reference")
        return None
    if reference is None:
        raise Unprocessable("style=reference needs a `reference` image (a caricature or painting)")
    limits = services.settings.limits
    name = f"reference ({reference.filename or 'unnamed'})"
    data = read_upload(reference, limits.max_photo_bytes, name)
    with services.decode_slots:
        decode_image(data, max_pixels=services.settings.max_photo_pixels, name=name, max_side=VALIDATION_SIDE)
    return f"reference{safe_suffix(reference.filename, '.img')}", data


def _validated_photos(services: ServicesDep, photos: list[UploadFile]) -> list[tuple[str, bytes]]:
    """[(stored name, bytes)] after decoding each one safely; 4xx naming the first bad photo."""
    limits = services.settings.limits
    if len(photos) < limits.min_photos:
        raise Unprocessable(f"photos: send at least {limits.min_photos} photos of the face from "
                            f"different views (got {len(photos)})")
    if len(photos) > limits.max_photos:
        raise TooLarge(f"photos: at most {limits.max_photos} photos per avatar (got {len(photos)})")
    out = []
    for i, upload in enumerate(photos):
        name = f"photo {i + 1} ({upload.filename or 'unnamed'})"
        data = read_upload(upload, limits.max_photo_bytes, name)
        with services.decode_slots:  # only the size leaves: no decoded array outlives its slot
            h, w = decode_image(data, max_pixels=services.settings.max_photo_pixels, name=name,
                                max_side=VALIDATION_SIDE).shape[:2]
        if min(h, w) < 64:
            raise Unprocessable(f"{name}: {w}x{h} pixels is too small; "
                                "send photos at least 64 pixels on each side")
        out.append((f"photo_{i:02d}{safe_suffix(upload.filename, '.img')}", data))
    return out


@router.post("", status_code=202, response_model=AvatarCreated,
             summary="Build an avatar from 2–12 photos of one face (neutral expression, several views)",
             responses={401: {}, 413: {}, 422: {}, 429: {}})
async def create_avatar(
    request: Request, services: ServicesDep, tenant: TenantDep,
    photos: Annotated[list[UploadFile], File(description="2–12 photos (JPEG, PNG, WebP, ...)")],
    style: Annotated[str, Form(description="caricature texture style: none, random (uses seed), "
                                           "a named style, or reference (with `reference`)")] = DEFAULT_STYLE,
    reference: Annotated[UploadFile | None, File(description="style=reference: an image whose "
                                                             "look the texture takes on")] = None,
    seed: Annotated[int | None, Form(ge=0, le=MAX_SEED, description="style=random: without it a random "
                                                                     "seed is chosen and recorded in the job")] = None,
    face_model: Annotated[str, Form()] = "builtin",
    texture_size: Annotated[int, Form()] = 1024,
    shape_style: Annotated[str, Form(description="caricature shape style of caricature.glb (`magicmirror "
                                                 "styles`); empty: classic")] = "",
) -> AvatarCreated:
    _check_options(services.settings, style, face_model, texture_size)
    _check_shape_style(shape_style)
    validated = await run_in_threadpool(_validated_photos, services, photos)
    style_image = await run_in_threadpool(_validated_reference, services, style, reference)
    created = await run_in_threadpool(_enqueue_build, services, tenant, validated, style_image,
                                      AvatarBuildArgs(photos=[], style=style, seed=seed, face_model=face_model,
                                                      texture_size=texture_size, shape_style=shape_style or None))
    request.app.state.metrics.jobs_created.labels("avatar.build").inc()
    return created


def _enqueue_build(services: ServicesDep, tenant: str, photos: list[tuple[str, bytes]],
                   reference: tuple[str, bytes] | None, options: AvatarBuildArgs) -> AvatarCreated:
    avatar = Avatar(tenant=tenant, face_model=options.face_model, style=options.style)
    job = Job(kind="avatar.build", tenant=tenant, avatar_id=avatar.avatar_id,
              max_attempts=services.settings.max_attempts)
    prefix = upload_prefix(job.job_id)
    staging = services.storage.staging_dir(f"upload-{job.job_id}")
    try:
        for name, data in photos + ([reference] if reference else []):
            (staging / name).write_bytes(data)
        services.storage.publish_folder(staging, prefix)
        job.args = options.model_copy(update={
            "photos": [f"{prefix}/{name}" for name, _ in photos],
            "reference": f"{prefix}/{reference[0]}" if reference else None}).with_seed().model_dump()
        avatar.job_id = job.job_id
        services.avatars.create(avatar)
        services.avatars.add_job(avatar.avatar_id, job.job_id)
        services.queue.enqueue(job)
    except BaseException:
        # Nothing is left behind when any step fails: no uploads, no record, no job.
        services.storage.discard_staging(f"upload-{job.job_id}")
        services.storage.delete_prefix(prefix)
        services.avatars.delete(avatar)
        services.queue.jobs.delete(job.job_id)
        raise
    return AvatarCreated(avatar_id=avatar.avatar_id, job_id=job.job_id)


@router.get("", response_model=AvatarList, summary="Your avatars, newest first")
def list_avatars(services: ServicesDep, tenant: TenantDep) -> AvatarList:
    return AvatarList(avatars=[AvatarView(**a.public()) for a in services.avatars.list(tenant)])


def owned_avatar(services: ServicesDep, tenant: str, avatar_id: str) -> Avatar:
    avatar = services.avatars.get(avatar_id, tenant)
    if avatar is None:
        raise NotFound(f"no avatar {avatar_id!r} (check the id; avatars of other keys are not visible)")
    return avatar


@router.get("/{avatar_id}", response_model=AvatarView, responses={404: {}})
def get_avatar(avatar_id: str, services: ServicesDep, tenant: TenantDep) -> AvatarView:
    return AvatarView(**owned_avatar(services, tenant, avatar_id).public())


@router.patch("/{avatar_id}", response_model=AvatarView, responses={404: {}, 422: {}},
              summary="Rename an avatar (the fields of AvatarPatch; others are refused)")
def patch_avatar(avatar_id: str, patch: AvatarPatch, services: ServicesDep, tenant: TenantDep) -> AvatarView:
    owned_avatar(services, tenant, avatar_id)
    if "name" in patch.model_fields_set:
        name = (patch.name or "").strip()
        if any(not ch.isprintable() for ch in name):
            raise Unprocessable("name: use printable characters only (no line breaks or control characters)")
        services.avatars.rename(avatar_id, name or None)
    return AvatarView(**owned_avatar(services, tenant, avatar_id).public())


@router.get("/{avatar_id}/jobs", response_model=JobList, responses={404: {}},
            summary="The avatar's jobs (its build and its video jobs), newest first")
def list_avatar_jobs(avatar_id: str, services: ServicesDep, tenant: TenantDep) -> JobList:
    owned_avatar(services, tenant, avatar_id)
    jobs = [j for j in map(services.queue.jobs.get, services.avatars.job_ids(avatar_id))
            if j is not None and j.tenant == tenant]  # expired jobs drop out
    jobs.sort(key=lambda j: j.created_at, reverse=True)
    return JobList(jobs=[JobView(**j.public()) for j in jobs])


@router.get("/{avatar_id}/assets/{name}", response_class=FileResponse, responses={404: {}},
            summary="Download an asset (regular.glb, caricature.glb, regular.vrm, caricature.vrm, texture.png, ...)")
def get_avatar_asset(avatar_id: str, name: str, services: ServicesDep, tenant: TenantDep) -> FileResponse:
    avatar = owned_avatar(services, tenant, avatar_id)
    return asset_response(services, f"avatar {avatar_id}", avatar.assets, avatar.state,
                          avatar_prefix(avatar_id), name)


@router.delete("/{avatar_id}", status_code=204, responses={404: {}},
               summary="Delete an avatar, its assets, its jobs and their uploads and outputs",
               description="A job still running for the avatar is cancelled: its worker loses the "
                           "job's lease at its next progress report and publishes nothing.")
def delete_avatar(avatar_id: str, services: ServicesDep, tenant: TenantDep) -> None:
    avatar = owned_avatar(services, tenant, avatar_id)
    job_ids = services.avatars.job_ids(avatar_id)
    services.avatars.delete(avatar)
    for job_id in job_ids:
        services.queue.jobs.delete(job_id)
        services.storage.delete_prefix(upload_prefix(job_id))
        services.storage.delete_prefix(job_prefix(job_id))
    services.storage.delete_prefix(avatar_prefix(avatar_id))
