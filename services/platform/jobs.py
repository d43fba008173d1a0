"""Jobs are data: an explicit state enum, a retry policy, JSON arguments, stored as a Redis hash.

A job's hash (`mm:job:<id>`) is the single source of truth the gateway shows; every change to it
is also appended to the job's event stream (`mm:job:<id>:events`) so clients can follow progress
(server-sent events) and replay what they missed. Arguments and results are JSON, never pickle.
"""

from __future__ import annotations

import json
import time
import uuid
from enum import StrEnum
from typing import Any

import redis
from pydantic import BaseModel, Field

from services.platform.keys import KEY_PREFIX, InvalidId, events_key, job_key  # noqa: F401 - re-exported

EVENTS_MAXLEN = 1000  # per job; progress is reported a few dozen times per job


class JobState(StrEnum):
    queued = "queued"
    running = "running"
    done = "done"
    failed = "failed"

    @property
    def finished(self) -> bool:
        return self in (JobState.done, JobState.failed)


def new_id() -> str:
    return uuid.uuid4().hex


class Job(BaseModel):
    """One unit of work. `progress` is 0..1 within the whole job; `stage` names the current step."""

    job_id: str = Field(default_factory=new_id)
    kind: str
    tenant: str
    queue: str = "static"
    state: JobState = JobState.queued
    stage: str = "queued"
    progress: float = 0.0
    attempts: int = 0
    max_attempts: int = 3
    error: str | None = None
    args: dict[str, Any] = Field(default_factory=dict)
    result: dict[str, Any] = Field(default_factory=dict)
    avatar_id: str | None = None
    owner: str | None = None
    created_at: float = Field(default_factory=time.time)
    updated_at: float = Field(default_factory=time.time)
    started_at: float | None = None  # first claim: started_at - created_at is the queue latency
    finished_at: float | None = None

    def to_redis(self) -> dict[str, str]:
        data = self.model_dump(mode="json")
        data["args"] = json.dumps(self.args)
        data["result"] = json.dumps(self.result)
        return {k: ("" if v is None else str(v)) for k, v in data.items()}

    @classmethod
    def from_redis(cls, fields: dict[str, str]) -> Job:
        data: dict[str, Any] = {k: (v if v != "" else None) for k, v in fields.items()}
        data["args"] = json.loads(data.get("args") or "{}")
        data["result"] = json.loads(data.get("result") or "{}")
        return cls.model_validate({k: v for k, v in data.items() if v is not None})

    def public(self) -> dict[str, Any]:
        """What the API shows: no owner (an internal lease) and no raw arguments."""
        return {
            "job_id": self.job_id, "kind": self.kind, "state": self.state.value,
            "stage": self.stage, "progress": round(self.progress, 4), "error": self.error,
            "attempts": self.attempts, "avatar_id": self.avatar_id,
            "assets": list(self.result.get("assets", [])),
            "created_at": self.created_at, "updated_at": self.updated_at,
            "started_at": self.started_at, "finished_at": self.finished_at,
        }


class JobStore:
    """Reads and writes job hashes and their event streams."""

    def __init__(self, client: redis.Redis) -> None:
        self.r = client

    def get(self, job_id: str) -> Job | None:
        """The job, or None when there is none (or `job_id` is not of the id format)."""
        try:
            fields = self.r.hgetall(job_key(job_id))
        except InvalidId:
            return None
        return Job.from_redis(fields) if fields else None

    def save(self, job: Job, pipe: redis.client.Pipeline | None = None) -> None:
        """Write the whole job and append an event with its public view."""
        job.updated_at = time.time()
        target = pipe if pipe is not None else self.r.pipeline()
        target.hset(job_key(job.job_id), mapping=job.to_redis())
        target.xadd(events_key(job.job_id), {"data": json.dumps(job.public())},
                    maxlen=EVENTS_MAXLEN, approximate=True)
        if pipe is None:
            target.execute()

    def update(self, job_id: str, **fields: Any) -> Job | None:
        """Set some fields (state, stage, progress, error...) and publish the new view."""
        job = self.get(job_id)
        if job is None:
            return None
        for name, value in fields.items():
            setattr(job, name, value)
        self.save(job)
        return job

    def events(self, job_id: str, last_id: str = "0-0", block_ms: int | None = None,
               count: int = 100) -> list[tuple[str, dict[str, Any]]]:
        """Events after `last_id` as (event id, public job view); blocks up to block_ms when none."""
        reply = self.r.xread({events_key(job_id): last_id}, count=count, block=block_ms)
        out: list[tuple[str, dict[str, Any]]] = []
        for _stream, entries in reply or []:
            for entry_id, fields in entries:
                out.append((entry_id, json.loads(fields["data"])))
        return out

    def expire(self, job_id: str, seconds: int, pipe: redis.client.Pipeline | None = None) -> None:
        target = pipe if pipe is not None else self.r
        target.expire(job_key(job_id), seconds)
        target.expire(events_key(job_id), seconds)

    def delete(self, job_id: str) -> None:
        self.r.delete(job_key(job_id), events_key(job_id))
