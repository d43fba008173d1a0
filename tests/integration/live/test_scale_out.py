"""Scale-out without code change: two instances of every service on one machine — two gateways,
two workers, two tracking and two translation services (split mode) — sharing jobs and live
sessions through one Redis, with no job or session handled twice."""

from __future__ import annotations

import asyncio
import threading
import time

import httpx
import pytest

from bench.loadgen import stream
from magicmirror.proto_gen import live_pb2 as pb
from magicmirror.translation.serving import weights_dir_for
from services.platform import bus
from services.platform.jobs import JobState, JobStore
from services.platform.redis_server import free_port
from tests.integration.conftest import http_ok
from tests.integration.live.conftest import LiveStack
from tests.integration.test_queue_faults import enqueue_canary

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (weights_dir_for("builtin") / "meta.json").is_file(),
                       reason="no trained builtin translator (magicmirror train)"),
]


def _second_gateway(stack) -> int:
    port = free_port()
    proc = stack.start("services.gateway", MM_PORT=str(port))
    proc.wait_until(http_ok(f"http://127.0.0.1:{port}/readyz"), what="answering /readyz")
    return port


def test_two_of_every_service_share_jobs_and_sessions(stack_factory, video_frames):
    # Leases long enough that an instance starved on a loaded host keeps its sessions: this test is
    # about how sessions are spread; failover has its own tests (test_leases, bench.failover).
    stack = stack_factory(workers=2, MM_LIVE_TRANSLATION="service", MM_LEASE_S="10")
    other_port = _second_gateway(stack)
    live = LiveStack(stack)
    for _ in range(2):
        live.start_tracking()
        stack.start("services.translation").wait_log("started")

    # Jobs: both workers take canary jobs from the one queue; each runs exactly once.
    jobs = [enqueue_canary(stack, steps=2, step_s=0.2) for _ in range(8)]
    store = JobStore(stack.r)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not all(store.get(j.job_id).state == JobState.done for j in jobs):
        time.sleep(0.2)
    finished = [store.get(j.job_id) for j in jobs]
    assert all(j.state == JobState.done and j.attempts == 1 for j in finished), [j.state for j in finished]

    # Live: four sessions, half through each gateway, each owned by exactly one tracking and one
    # translation instance, every result a caricature answered once.
    avatars = [live.avatar() for _ in range(4)]
    urls = [live.ws_url(a) for a in avatars]
    urls[2:] = [u.replace(f":{stack.port}/", f":{other_port}/") for u in urls[2:]]
    holder: dict = {}

    async def four():
        return await asyncio.gather(*(stream(u, video_frames[:150], 15) for u in urls))

    thread = threading.Thread(target=lambda: holder.update(reports=asyncio.run(four())), daemon=True)
    thread.start()
    trackers: dict[str, set[str]] = {}
    translators: dict[str, set[str]] = {}
    while thread.is_alive():
        for sid in stack.r.smembers(bus.SESSIONS):
            for key, seen in ((bus.lease_key(sid), trackers), (bus.lease_key(sid, "translation"), translators)):
                holder_id = stack.r.get(key)
                if holder_id:
                    seen.setdefault(sid, set()).add(holder_id)
        time.sleep(0.1)
    thread.join(5)
    assert len(trackers) == 4 and all(len(o) == 1 for o in trackers.values()), trackers
    assert len(set().union(*trackers.values())) == 2, "both tracking instances should take sessions"
    assert len(translators) == 4 and all(len(o) == 1 for o in translators.values()), translators
    for report in holder["reports"]:
        tracked = [r for r in report.results if not r.lost]
        assert len(tracked) >= 10, (report.errors, stack.logs()[-3000:])
        assert all(r.mode == pb.MODE_CARICATURE for r in tracked)
        seqs = [r.seq for r in report.results]
        assert seqs == sorted(set(seqs))
    with httpx.Client(timeout=10) as c:
        for port in (stack.port, other_port):
            assert c.get(f"http://127.0.0.1:{port}/readyz").status_code == 200
