"""Offline video jobs: upload a video for a ready avatar → a job producing per-frame weights
(JSON, CSV), an animated caricature GLB and an MP4 preview (listed on the job when done)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Request, UploadFile
from fastapi.concurrency import run_in_threadpool

from magicmirror.errors import InputError
from magicmirror.media.video import open_video, probe_video
from services.gateway.deps import Services, ServicesDep, TenantDep
from services.gateway.errors import Conflict, TooLarge, Unprocessable
from services.gateway.routes.avatars import owned_avatar
from services.gateway.schemas import JobCreated
from services.gateway.uploads import safe_suffix, save_upload
from services.platform.avatars import AvatarState
from services.platform.job_args import VideoTranslateArgs
from services.platform.jobs import Job
from services.platform.layout import upload_prefix

router = APIRouter(prefix="/v1/avatars", tags=["videos"])


@router.post("/{avatar_id}/videos", status_code=202, response_model=JobCreated,
             responses={401: {}, 404: {}, 409: {}, 413: {}, 422: {}},
             summary="Translate an uploaded video of a face into the avatar's caricature, offline")
async def create_video_job(avatar_id: str, request: Request, services: ServicesDep, tenant: TenantDep,
                           video: Annotated[UploadFile, File(description="MP4, WebM, MOV, AVI ...")],
                           calibrate_at: Annotated[float, Form(ge=0.0, le=3600.0, description=(
                               "start (s) of a second where the face is neutral: the driver's identity "
                               "and resting expression are calibrated on it"))] = 0.0) -> JobCreated:
    avatar = owned_avatar(services, tenant, avatar_id)
    if avatar.state is not AvatarState.ready:
        raise Conflict(f"avatar {avatar_id} is {avatar.state}, not ready: wait for its build job "
                       f"{avatar.job_id} to finish")
    created = await run_in_threadpool(_store_and_enqueue, services, tenant, avatar_id, video, calibrate_at)
    request.app.state.metrics.jobs_created.labels("video.translate").inc()
    return created


def _store_and_enqueue(services: Services, tenant: str, avatar_id: str, video: UploadFile,
                       calibrate_at: float = 0.0) -> JobCreated:
    limits = services.settings.limits
    job = Job(kind="video.translate", tenant=tenant, avatar_id=avatar_id,
              max_attempts=services.settings.max_attempts)
    owner = f"upload-{job.job_id}"
    staging = services.storage.staging_dir(owner)
    name = f"video{safe_suffix(video.filename, '.mp4')}"
    try:
        label = f"video ({video.filename or 'unnamed'})"
        save_upload(video, staging / name, limits.max_video_bytes, label)
        try:
            info = open_video(staging / name)
        except InputError as exc:  # its message names the server-side path: name the upload instead
            reason = str(exc).split(": ", 1)[-1]
            raise Unprocessable(f"{label}: {reason}; send an MP4, WebM or MOV file") from None
        if info.width * info.height > limits.max_video_pixels:
            raise TooLarge(f"{label}: {info.width}x{info.height} is over {limits.max_video_pixels} pixels "
                           "per frame; scale it down (1080p at most)")
        try:  # the length counted while decoding: a raw stream or a forged header declares anything
            info = probe_video(staging / name, limits.max_video_seconds, name=label)
        except InputError as exc:
            raise TooLarge(str(exc)) from None
        prefix = upload_prefix(job.job_id)
        services.storage.publish_folder(staging, prefix)
        job.args = VideoTranslateArgs(video=f"{prefix}/{name}", avatar_id=avatar_id, fps=info.fps,
                                      frames=info.frame_count, calibrate_at=calibrate_at).model_dump()
        services.avatars.add_job(avatar_id, job.job_id)
        services.queue.enqueue(job)
    except BaseException:
        services.storage.discard_staging(owner)
        services.storage.delete_prefix(upload_prefix(job.job_id))
        services.queue.jobs.delete(job.job_id)
        raise
    return JobCreated(job_id=job.job_id)
