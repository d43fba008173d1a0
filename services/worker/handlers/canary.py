"""The canary job: a few timed steps that each write an artifact, published together at the end.

It exercises everything a real job does (claim, heartbeat, progress events, staging, atomic
publish, ack, reclaim after a crash) in a second or two, so operators and tests can check the
queue and the workers without building an avatar. Args: steps (1..100), step_s (0..10 s).
"""

from __future__ import annotations

import hashlib
import json
import time

from magicmirror.errors import InputError
from services.platform.layout import job_prefix
from services.worker.context import Handler, JobContext


def canary_prefix(job_id: str) -> str:
    return job_prefix(job_id)


def canary_payload(job_id: str, step: int) -> bytes:
    """The bytes step `step` writes: deterministic, so a reader can check an artifact is intact."""
    return hashlib.sha256(f"{job_id}:{step}".encode()).hexdigest().encode() * 64


class CanaryHandler(Handler):
    kind = "canary"

    def run(self, ctx: JobContext) -> dict:
        steps = int(ctx.job.args.get("steps", 3))
        step_s = float(ctx.job.args.get("step_s", 0.1))
        if not 1 <= steps <= 100 or not 0 <= step_s <= 10:
            raise InputError("canary: steps must be 1..100 and step_s 0..10")
        staging = ctx.staging()
        names = []
        for step in range(steps):
            ctx.progress(f"step {step + 1}/{steps}", step / steps)
            time.sleep(step_s)
            name = f"step_{step:03d}.bin"
            (staging / name).write_bytes(canary_payload(ctx.job.job_id, step))
            names.append(name)
        (staging / "manifest.json").write_text(json.dumps({"steps": steps, "files": names}))
        names.append("manifest.json")
        ctx.progress("publishing", 0.99)
        ctx.storage.publish_folder(staging, canary_prefix(ctx.job.job_id))
        return {"assets": names, "prefix": canary_prefix(ctx.job.job_id)}
