"""Tracking failover: `python -m bench.failover [--kills 20]` -> bench/results/failover.json.

The real gateway, Redis and two tracking instances on loopback; one live session streams a real
video at 15 fps for the whole run. Each round SIGKILLs the instance that owns the session and
measures the gap in results around the kill (the longest time between consecutive results
from 1 s before it until the replacement starts, and kill -> the result that ends that gap), then (3 s later)
starts a replacement instance and lets the session settle.
Acceptance (issue 19): p95 of the gap <= 2 s over 20 kills.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from bench.common import write_result  # noqa: E402
from bench.loadgen import encode_video, stream, with_ticket  # noqa: E402

VIDEO = Path(__file__).resolve().parents[2] / "shared/fixtures/faces/videos/liveportrait/d3.mp4"
FPS = 15.0


def owner_pid(stack) -> int | None:
    """The pid of the tracking instance holding the only live session (its id embeds the pid)."""
    from services.platform import bus

    sids = list(stack.live_r.smembers(bus.SESSIONS))
    owner = stack.live_r.get(bus.lease_key(sids[0])) if len(sids) == 1 else None
    return int(owner.split("-")[1]) if owner else None


def wait_for(condition, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.02)
    return None


def run(kills: int) -> dict:
    from bench.testing_avatar import make_builtin_avatar
    from services.platform.avatars import AvatarState
    from tests.integration.conftest import API_KEYS, TENANTS, Stack

    frames = encode_video(VIDEO, n=300)
    with tempfile.TemporaryDirectory() as tmp:
        stack = Stack(Path(tmp), live_redis=True)
        try:
            stack.start_gateway(MM_LOG_LEVEL="WARNING")
            tracking = [stack.start("services.tracking", MM_LOG_LEVEL="INFO") for _ in range(2)]
            for proc in tracking:
                proc.wait_log("started", timeout_s=120)
            avatar = make_builtin_avatar(stack.r, stack.storage, TENANTS["a"], AvatarState.ready)
            url = with_ticket(f"ws://127.0.0.1:{stack.port}/v1/avatars/{avatar.avatar_id}/live", API_KEYS["a"])
            clip = frames * int(kills * 40 * FPS / len(frames) + 2)  # outlasts the run
            holder: dict = {}
            session = threading.Thread(target=lambda: holder.update(report=asyncio.run(stream(url, clip, FPS))),
                                       daemon=True)
            session.start()
            rounds = []
            assert wait_for(lambda: owner_pid(stack), 60), "no instance took the session"
            time.sleep(3.0)
            for _ in range(kills):
                pid = owner_pid(stack)
                victim = next(p for p in tracking if p.pid == pid)
                killed_at = time.perf_counter()
                victim.kill()
                tracking.remove(victim)
                new = wait_for(lambda victim_pid=pid: (p := owner_pid(stack)) and p != victim_pid and p, 15)
                # The replacement starts once the takeover is over: its model loading would
                # otherwise compete for the 2 cores with the survivor's first frames (a restart
                # by the launcher comes 0.5 s after the death; under k8s, seconds later).
                time.sleep(3.0)
                rounds.append({"killed_at": killed_at, "until": time.perf_counter(), "new_owner": bool(new)})
                tracking.append(stack.start("services.tracking", MM_LOG_LEVEL="INFO"))
                tracking[-1].wait_log("started", timeout_s=120)
                time.sleep(2.0)  # results flow again before the next kill
                print(f"kill {len(rounds)}: taken over: {bool(new)}", flush=True)
            # end the session: the stream runs on; its report is read from the times so far
        finally:
            stack.close()
        session.join(30)
    report = holder.get("report")
    times = np.asarray(report.result_times if report else [])
    gaps, resumed = [], []
    for r in rounds:
        # The largest gap between consecutive results from just before the kill until the
        # replacement starts (a result already on its way when the owner died may arrive just
        # after the kill; the replacement's start-up is not the takeover).
        k = r["killed_at"]
        window = times[(times > k - 1.0) & (times < r["until"])]
        steps = np.diff(window)
        if window.size < 2 or window[-1] < k:
            gaps.append(float("inf"))
            resumed.append(float("inf"))
            continue
        i = int(np.argmax(steps))
        gaps.append(float(steps[i]))
        resumed.append(float(window[i + 1] - k))
    return {"kills": kills, "gaps_s": [round(g, 3) for g in gaps], "resumed_s": [round(g, 3) for g in resumed],
            "gap_p50_s": round(float(np.percentile(gaps, 50)), 3),
            "gap_p95_s": round(float(np.percentile(gaps, 95)), 3), "gap_max_s": round(max(gaps), 3),
            "resumed_p95_s": round(float(np.percentile(resumed, 95)), 3),
            "target_p95_s": 2.0, "met": bool(np.percentile(gaps, 95) <= 2.0),
            "load_average": Path("/proc/loadavg").read_text().split()[:3]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=20)
    args = parser.parse_args(argv)
    if not VIDEO.is_file():
        print(f"skipped: {VIDEO} not found (../shared is absent)")
        return 0
    result = run(args.kills)
    print({k: v for k, v in result.items() if k not in ("gaps_s", "resumed_s")})
    write_result("failover", result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
