"""Faults during live sessions: a tracking instance killed (SIGKILL), Redis restarted."""

from __future__ import annotations

import asyncio
import threading
import time

import pytest

from bench.loadgen import stream
from magicmirror.proto_gen import live_pb2 as pb

pytestmark = pytest.mark.slow


def in_background(url, frames, fps=30.0):
    """Run a session in a thread; returns (thread, holder) where holder['report'] appears at the end."""
    holder: dict = {}

    def run():
        holder["report"] = asyncio.run(stream(url, frames, fps, settle_s=1.0))

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread, holder


def wait_for_owner(live, timeout_s=15.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        owner = live.owner_of_only_session()
        if owner:
            return owner.decode() if isinstance(owner, bytes) else owner
        time.sleep(0.05)
    raise TimeoutError("no tracking instance took the session")


def test_killed_tracking_instance_hands_the_session_over_within_3_s(live, video_frames):
    live.start_tracking()  # a second instance to take over
    thread, holder = in_background(live.ws_url(live.avatar()), video_frames[:300])
    owner = wait_for_owner(live)
    time.sleep(2.0)  # let results flow
    victim = next(p for p in live.tracking if f"-{p.pid}-" in owner)
    killed_at, killed_wall = time.perf_counter(), time.time()
    victim.kill()
    deadline = time.monotonic() + 3.0
    while (new_owner := wait_for_owner(live)) == owner and time.monotonic() < deadline:
        time.sleep(0.05)
    assert new_owner != owner and f"-{victim.pid}-" not in new_owner
    thread.join(30)
    report = holder["report"]
    after = [t for t in report.result_times if t > killed_at]
    assert after, f"no results after the kill:\n{live.stack.logs()}"
    resumed_s = after[0] - killed_at
    took = [line for line in live.stack.logs().splitlines() if "took session" in line or "ready in" in line]
    assert resumed_s < 3.0, (resumed_s, killed_wall, took)
    assert not report.errors, report.errors
    # the counts continue across the move: later results report at least the earlier drops
    assert report.results[-1].dropped >= max(r.dropped for r in report.results if r.seq < report.results[-1].seq)


def test_killed_only_instance_ends_the_session_with_a_reason(live, video_frames):
    thread, holder = in_background(live.ws_url(live.avatar()), video_frames[:240])
    wait_for_owner(live)
    time.sleep(1.0)
    killed_at = time.perf_counter()
    live.tracking[0].kill()
    thread.join(30)
    report = holder["report"]
    fatal = [(e, t) for e, t in zip(report.errors, report.error_times, strict=True) if e.fatal]
    assert fatal, f"no fatal error:\n{live.stack.logs()}"
    error, at = fatal[0]
    assert error.code == pb.Error.NO_SERVICE and "no tracking service" in error.message
    assert at - killed_at < 3.0 + 1.5 + 0.5  # lease expiry + the gateway's 3 s + a watch period
    assert report.end is not None and report.end.reason == error.message


def test_redis_restart_sessions_resume_within_3_s(live, video_frames):
    thread, holder = in_background(live.ws_url(live.avatar()), video_frames[:300])
    wait_for_owner(live)
    time.sleep(1.5)
    live.stack.redis.stop()
    time.sleep(1.0)
    live.stack.redis.start()
    back_at = time.perf_counter()
    thread.join(40)
    report = holder["report"]
    after = [t for t in report.result_times if t > back_at]
    assert after, f"no results after Redis came back:\n{live.stack.logs()}"
    assert after[0] - back_at < 3.0, after[0] - back_at
    assert not [e for e in report.errors if e.fatal], report.errors


def test_two_instances_share_sessions_each_with_one_owner(live, video_frames):
    live.start_tracking()
    avatars = [live.avatar() for _ in range(4)]

    async def four():
        return await asyncio.gather(*(stream(live.ws_url(a), video_frames[:60], 15) for a in avatars))

    holder: dict = {}
    thread = threading.Thread(target=lambda: holder.update(reports=asyncio.run(four())), daemon=True)
    thread.start()
    owners: dict[str, set[str]] = {}
    deadline = time.monotonic() + 6.0
    from services.platform import bus

    while time.monotonic() < deadline and thread.is_alive():
        for sid in live.stack.r.smembers(bus.SESSIONS):
            holder_id = live.stack.r.get(bus.lease_key(sid))
            if holder_id:
                owners.setdefault(sid, set()).add(holder_id)
        time.sleep(0.1)
    thread.join(30)
    assert len(owners) == 4
    assert all(len(o) == 1 for o in owners.values()), owners  # nobody handed over, nobody shared
    assert len(set().union(*owners.values())) == 2  # both instances took sessions
    for report in holder["reports"]:
        seqs = [r.seq for r in report.results]
        assert seqs == sorted(set(seqs)) and seqs  # each frame answered at most once
