"""Jobs: state, progress events (server-sent events), and output assets."""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header
from fastapi.responses import FileResponse, StreamingResponse

from services.gateway.assets import asset_response
from services.gateway.deps import Services, ServicesDep, TenantDep
from services.gateway.errors import NotFound
from services.gateway.schemas import JobView
from services.platform.connection import UNAVAILABLE
from services.platform.jobs import Job, events_key
from services.platform.layout import job_prefix

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])
KEEPALIVE_S = 15


def owned_job(services: Services, tenant: str, job_id: str) -> Job:
    job = services.queue.jobs.get(job_id)
    if job is None or job.tenant != tenant:
        raise NotFound(f"no job {job_id!r} (check the id; jobs of other keys are not visible)")
    return job


@router.get("/{job_id}", response_model=JobView, responses={404: {}})
def get_job(job_id: str, services: ServicesDep, tenant: TenantDep) -> JobView:
    return JobView(**owned_job(services, tenant, job_id).public())


async def _event_stream(services: Services, job: Job, last_id: str) -> AsyncIterator[str]:
    """Every change of the job after `last_id`, as SSE `job` events; ends after done/failed.
    Waits on Redis asynchronously, so an open stream holds no worker thread."""
    yield "retry: 2000\n\n"  # a reconnecting EventSource waits 2 s and resumes from Last-Event-ID
    key = events_key(job.job_id)
    while True:
        try:
            reply = await services.aredis.xread({key: last_id}, count=100, block=KEEPALIVE_S * 1000)
        except UNAVAILABLE:
            return
        if not reply:
            yield ": keep-alive\n\n"
            continue
        for _stream, entries in reply:
            for event_id, fields in entries:
                last_id = event_id
                yield f"id: {event_id}\nevent: job\ndata: {fields['data']}\n\n"
                if json.loads(fields["data"])["state"] in ("done", "failed"):
                    return


@router.get("/{job_id}/events", summary="Job changes as server-sent events (event: job)",
            response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}, 404: {}})
def job_events(job_id: str, services: ServicesDep, tenant: TenantDep,
               last_event_id: Annotated[str | None, Header()] = None) -> StreamingResponse:
    job = owned_job(services, tenant, job_id)
    start = last_event_id if last_event_id and _is_stream_id(last_event_id) else "0-0"
    return StreamingResponse(_event_stream(services, job, start), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


def _is_stream_id(text: str) -> bool:
    left, _, right = text.partition("-")
    return left.isdigit() and right.isdigit()


@router.get("/{job_id}/assets/{name}", response_class=FileResponse, responses={404: {}},
            summary="Download a job's output (weights.json, weights.csv, caricature_animated.glb, preview.mp4)")
def get_job_asset(job_id: str, name: str, services: ServicesDep, tenant: TenantDep) -> FileResponse:
    job = owned_job(services, tenant, job_id)
    return asset_response(services, f"job {job_id}", list(job.result.get("assets", [])), job.state,
                          job.result.get("prefix", job_prefix(job_id)), name)
