"""What a job handler gets: its job, storage, the avatar records, the worker's settings and a progress reporter."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from services.common.settings import WorkerSettings
from services.platform.avatars import AvatarStore
from services.platform.connection import UNAVAILABLE
from services.platform.jobs import Job
from services.platform.queue import Claim, JobQueue
from services.platform.storage import LocalStorage

log = logging.getLogger(__name__)


@dataclass
class JobContext:
    claim: Claim
    queue: JobQueue
    storage: LocalStorage
    avatars: AvatarStore
    settings: WorkerSettings

    @property
    def job(self) -> Job:
        return self.claim.job

    def progress(self, stage: str, fraction: float) -> None:
        """Report progress (0..1 of the whole job). Raises LeaseLost if another worker owns the job;
        a Redis outage only skips the report (the final state is recorded with retries)."""
        try:
            self.queue.progress(self.claim, stage, fraction)
        except UNAVAILABLE as exc:
            log.warning("job %s: progress not recorded (%s)", self.job.job_id, exc)

    def staging(self) -> Path:
        """A fresh, empty folder to build this attempt's artifacts in (a crashed attempt's is removed)."""
        return self.storage.staging_dir(self.job.job_id, self.job.attempts)

    def discard_staging(self) -> None:
        """Remove this attempt's staging folder (what was not published)."""
        self.storage.discard_staging(self.job.job_id, self.job.attempts)


class Handler:
    """A job kind. `run` returns the job's result (JSON: include "assets", a list of names);
    `on_failed` is called once when the job fails for good."""

    kind: str = ""

    def run(self, ctx: JobContext) -> dict:
        raise NotImplementedError

    def on_failed(self, ctx: JobContext, error: str) -> None:
        ctx.storage.discard_staging(ctx.job.job_id)  # every attempt's: the job is over
