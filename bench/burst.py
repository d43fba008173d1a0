"""A burst of static jobs through the real gateway, Redis and workers on loopback, with 1 then
2 workers -> bench/results/burst.json.

    python -m bench.burst                     # 50 avatar builds per worker count
    python -m bench.burst --jobs 10 --workers 1,2

Every job is a real avatar build (POST /v1/avatars) of a small photo set (facegeo_S3_man_phone,
six 256x256 views; builtin face model, no texture) submitted all at once. Per job: queue latency
(submitted -> a worker starts it), run time (start -> done) and end-to-end time, from the
timestamps of the job's own event stream in Redis. Per burst: whether all completed, each
exactly once, and throughput (jobs per minute from the first submission to the last completion).
It stops by itself; nothing leaves the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from bench.common import write_result

PHOTOS = Path(__file__).resolve().parents[2] / "shared/fixtures/faces/multiview/facegeo_S3_man_phone"
OPTIONS = {"style": "none", "face_model": "builtin", "texture_size": "256"}


def event_times(r, job_id: str) -> dict[str, float]:
    """Seconds (Redis clock) of the job's first queued, first running and done events, and the
    number of done events."""
    out: dict[str, float] = {"done_events": 0}
    for entry_id, fields in r.xrange(f"mm:job:{job_id}:events"):
        t = int(entry_id.split("-")[0]) / 1e3
        state = json.loads(fields["data"])["state"]
        if state == "done":
            out["done_events"] += 1
        out.setdefault(state, t)
    return out


def stats(values: list[float]) -> dict:
    a = np.asarray(values, float)
    return {"p50_s": round(float(np.percentile(a, 50)), 2), "p95_s": round(float(np.percentile(a, 95)), 2),
            "max_s": round(float(a.max()), 2), "mean_s": round(float(a.mean()), 2)}


def burst(n_jobs: int, n_workers: int, photos: list[Path], timeout_s: float) -> dict:
    from tests.integration.conftest import API_KEYS, Stack

    files = [("photos", (p.name, p.read_bytes(), "image/png")) for p in photos]
    with tempfile.TemporaryDirectory() as tmp:
        stack = Stack(Path(tmp))
        try:
            stack.start_gateway(MM_LOG_LEVEL="WARNING", MM_LIMIT_REQUESTS_PER_MINUTE="0")
            for _ in range(n_workers):
                stack.start_worker(MM_LOG_LEVEL="INFO", MM_VISIBILITY_TIMEOUT_S="60")
            with httpx.Client(base_url=stack.url(), headers={"X-API-Key": API_KEYS["a"]}, timeout=60) as client:
                t0 = time.time()
                jobs = []
                for _ in range(n_jobs):
                    reply = client.post("/v1/avatars", files=files, data=OPTIONS)
                    reply.raise_for_status()
                    jobs.append(reply.json()["job_id"])
                submitted_s = time.time() - t0
                deadline = time.monotonic() + timeout_s
                pending = set(jobs)
                while pending and time.monotonic() < deadline:
                    pending = {j for j in pending
                               if stack.r.hget(f"mm:job:{j}", "state") not in ("done", "failed")}
                    time.sleep(0.5)
            records = [stack.r.hgetall(f"mm:job:{j}") for j in jobs]
            times = [event_times(stack.r, j) for j in jobs]
            owners = sorted({rec.get("owner") or "" for rec in records})
        finally:
            stack.close()
    done = [t for rec, t in zip(records, times, strict=True) if rec.get("state") == "done"]
    queue = [t["running"] - t["queued"] for t in done]
    run = [t["done"] - t["running"] for t in done]
    total = [t["done"] - t["queued"] for t in done]
    span = max(t["done"] for t in done) - min(t["queued"] for t in done) if done else float("nan")
    return {
        "workers": n_workers, "jobs": n_jobs, "submit_s": round(submitted_s, 2),
        "completed": len(done), "failed": sum(rec.get("state") == "failed" for rec in records),
        "unfinished": len(pending),
        "each_completed_once": all(t["done_events"] == 1 for t in done) and
        all(int(rec.get("attempts", 0)) == 1 for rec in records if rec.get("state") == "done"),
        "distinct_workers_used": len([o for o in owners if o]),
        "queue_latency": stats(queue) if queue else None,
        "run_time": stats(run) if run else None,
        "end_to_end": stats(total) if total else None,
        "makespan_s": round(span, 2),
        "throughput_jobs_per_min": round(len(done) / span * 60, 2) if done else 0.0,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.burst", description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=50, help="jobs per burst (default 50)")
    parser.add_argument("--workers", default="1,2", help="worker counts to run, in order")
    parser.add_argument("--timeout-minutes", type=float, default=60.0, help="give up on a burst after this")
    args = parser.parse_args(argv)
    photos = sorted(PHOTOS.glob("*.png"))
    if len(photos) < 2:
        print(f"skipped: {PHOTOS} not found (../shared is absent)")
        return 0
    result: dict = {"photo_set": f"{PHOTOS.name} ({len(photos)} views, 256x256)", "options": OPTIONS,
                    "load_average_1m_at_start": round(os.getloadavg()[0], 2),
                    "command": "python -m bench.burst " + " ".join(argv if argv is not None else sys.argv[1:]),
                    "short_run": args.jobs < 50,  # the burst is 50 jobs
                    "bursts": []}
    for n in [int(w) for w in args.workers.split(",")]:
        row = burst(args.jobs, n, photos, args.timeout_minutes * 60)
        result["bursts"].append(row)
        print(f"{n} worker(s):", row, flush=True)
    result["load_average_1m_at_end"] = round(os.getloadavg()[0], 2)
    rows = result["bursts"]
    result["acceptance"] = {"all_jobs_completed_once": all(
        r["completed"] == r["jobs"] and r["each_completed_once"] for r in rows)}
    if len(rows) >= 2 and rows[0]["throughput_jobs_per_min"]:
        result["throughput_ratio_last_vs_first"] = round(
            rows[-1]["throughput_jobs_per_min"] / rows[0]["throughput_jobs_per_min"], 2)
    path = write_result("burst", result)
    print("acceptance:", result["acceptance"], "->", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
