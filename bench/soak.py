"""Live soak: N sessions at 30 fps for a while, through the real gateway, Redis and tracking
processes on loopback -> bench/results/soak.json.

    python -m bench.soak                      # ramp to the largest N holding >= 25 fps, then 10 min
    python -m bench.soak --minutes 1 --sessions 2 --ramp-seconds 15

1. ramp: N = 1, 2, ... sessions for --ramp-seconds each; the largest N whose every session gets
   >= 25 results/s (the issue's bar) is the capacity on this machine, now.
2. soak: that N (or --sessions) for --minutes: results/s and dropped frames per session,
   p50/p95/p99 frame-to-result latency (client clock, send -> result), and the resident memory
   of every process (gateway, both Redis servers, tracking instances) plus the live bus's
   used_memory, from --warmup-seconds into the soak to its last sample while the sessions still
   stream: growth <= 10% is the bar. The warm-up (default 60 s, added to --minutes) lets the session streams
   reach their MAXLEN and the allocators their working set, so a filled buffer is not a leak.
It stops by itself; nothing leaves the machine.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import asyncio  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from bench.common import write_result  # noqa: E402
from bench.loadgen import SessionReport, encode_video, stream, with_ticket  # noqa: E402

VIDEO = Path(__file__).resolve().parents[2] / "shared/fixtures/faces/videos/liveportrait/d3.mp4"
FPS = 30.0
HOLD_FPS = 25.0
MAX_GROWTH = 0.10


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


class MemorySampler(threading.Thread):
    """RSS of each process, and the live-bus Redis's used_memory, every `interval_s` seconds while
    the soak runs."""

    def __init__(self, pids: dict[str, int], redis_client, warmup_s: float, interval_s: float = 5.0) -> None:
        super().__init__(daemon=True)
        self.pids, self.redis, self.warmup_s, self.interval_s = pids, redis_client, warmup_s, interval_s
        self.times: list[float] = []
        self.samples: dict[str, list[float]] = {name: [] for name in [*pids, "redis_live_used_memory"]}
        self.stopped = threading.Event()
        self.t0 = time.perf_counter()

    def sample(self) -> None:
        self.times.append(time.perf_counter() - self.t0)
        for name, pid in self.pids.items():
            self.samples[name].append(rss_mb(pid))
        self.samples["redis_live_used_memory"].append(self.redis.info("memory")["used_memory"] / 2**20)

    def run(self) -> None:
        self.sample()
        while not self.stopped.wait(self.interval_s):
            self.sample()

    def report(self) -> dict:
        """Growth from the first sample at or after the warm-up to the last one taken mid-run."""
        base = next((i for i, t in enumerate(self.times) if t >= self.warmup_s), 0)
        out = {}
        for name, values in self.samples.items():
            first, last = values[base], values[-1]
            out[name] = {"before_warmup_mb": round(values[0], 1), "start_mb": round(first, 1),
                         "end_mb": round(last, 1), "peak_mb": round(max(values), 1),
                         "growth": round(last / first - 1, 4)}
        return {"baseline_at_s": round(self.times[base], 1), "end_at_s": round(self.times[-1], 1),
                "processes": out}


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_use(pids: dict[str, int], before: dict[str, float], seconds: float, results: int) -> dict:
    """Cores each server process used, and CPU per result over all of them: on a machine shared
    with other jobs this says what the code would carry on idle cores, whatever share it got."""
    used = {name: cpu_seconds(pid) - before[name] for name, pid in pids.items()}
    per_result_ms = sum(used.values()) / max(results, 1) * 1e3
    cores = os.cpu_count() or 1
    return {"cores_used": {k: round(v / seconds, 3) for k, v in used.items()},
            "cpu_ms_per_result": round(per_result_ms, 2),
            "sessions_at_30fps_on_idle_cores_estimate": round(cores * 1000 / per_result_ms / FPS, 1)}


def session_summary(report: SessionReport) -> dict:
    return {"sent": report.sent, "results": len(report.results),
            "results_per_s": round(report.results_per_s, 2), "dropped": report.dropped,
            "p50_ms": round(report.latency_ms(50), 1), "p95_ms": round(report.latency_ms(95), 1),
            "p99_ms": round(report.latency_ms(99), 1), "errors": [e.message for e in report.errors][:3],
            "end": report.end.reason if report.end is not None else None}


def combined(reports: list[SessionReport], seconds: float) -> dict:
    latencies = np.concatenate([np.asarray(r.latencies_ms) for r in reports if r.latencies_ms] or [[np.nan]])
    return {"sessions": len(reports), "wall_s": round(seconds, 1),
            "duration_s": round(float(np.mean([r.duration_s for r in reports])), 1),
            "results_per_s_total": round(sum(r.results_per_s for r in reports), 2),
            "results_per_s_min_session": round(min(r.results_per_s for r in reports), 2),
            "p50_ms": round(float(np.nanpercentile(latencies, 50)), 1),
            "p95_ms": round(float(np.nanpercentile(latencies, 95)), 1),
            "p99_ms": round(float(np.nanpercentile(latencies, 99)), 1),
            "dropped_total": sum(r.dropped for r in reports),
            "sent_total": sum(r.sent for r in reports)}


class LiveRig:
    """Redis (the persistent job store and the memory-only live bus, as the launcher runs them) +
    gateway + tracking instances in a temporary folder; ready avatars on demand."""

    def __init__(self, root: Path, tracking: int) -> None:
        from tests.integration.conftest import Stack

        self.stack = Stack(root, live_redis=True)
        self.gateway = self.stack.start_gateway(MM_LOG_LEVEL="WARNING",
                                                MM_LIVE_MAX_SESSIONS_PER_TENANT="64",
                                                MM_LIMIT_REQUESTS_PER_MINUTE="0")
        self.tracking = [self.stack.start("services.tracking", MM_LOG_LEVEL="INFO") for _ in range(tracking)]
        for proc in self.tracking:
            proc.wait_log("started", timeout_s=120)

    def pids(self) -> dict[str, int]:
        return {"gateway": self.gateway.pid, "redis": self.stack.redis.process.pid,
                "redis_live": self.stack.live_redis.process.pid,
                **{f"tracking{i}": p.pid for i, p in enumerate(self.tracking)}}

    def urls(self, n: int) -> list[str]:
        from bench.testing_avatar import make_builtin_avatar
        from services.platform.avatars import AvatarState
        from tests.integration.conftest import API_KEYS, TENANTS

        out = []
        for _ in range(n):
            avatar = make_builtin_avatar(self.stack.r, self.stack.storage, TENANTS["a"], AvatarState.ready)
            out.append(with_ticket(f"ws://127.0.0.1:{self.stack.port}/v1/avatars/{avatar.avatar_id}/live",
                                   API_KEYS["a"]))
        return out

    def run(self, n: int, frames, seconds: float) -> tuple[list[SessionReport], float]:
        clip = (frames * (int(seconds * FPS) // len(frames) + 1))[: int(seconds * FPS)]
        urls = self.urls(n)

        async def all_sessions():
            return await asyncio.gather(*(stream(u, clip, FPS) for u in urls))

        pids = self.pids()
        before = {k: cpu_seconds(p) for k, p in pids.items()}
        t0 = time.perf_counter()
        reports = asyncio.run(all_sessions())
        seconds = time.perf_counter() - t0
        self.last_cpu = cpu_use(pids, before, seconds, sum(len(r.results) for r in reports))
        return reports, seconds

    def close(self) -> None:
        self.stack.close()


def ramp(rig: LiveRig, frames, seconds: float, max_sessions: int) -> tuple[int, list[dict]]:
    """The largest N (1..max_sessions) whose every session held >= HOLD_FPS results/s."""
    trials, best = [], 0
    for n in range(1, max_sessions + 1):
        reports, _ = rig.run(n, frames, seconds)
        held = all(r.results_per_s >= HOLD_FPS for r in reports)
        trials.append({**combined(reports, seconds), "held_25_fps": held, "cpu": rig.last_cpu})
        print(f"ramp {n} sessions: {trials[-1]}", flush=True)
        if not held:
            break
        best = n
    return best, trials


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.soak", description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="soak duration (default 10)")
    parser.add_argument("--sessions", type=int, default=None,
                        help="sessions in the soak (default: the largest N the ramp found, at least 1)")
    parser.add_argument("--ramp-seconds", type=float, default=20.0, help="length of each ramp step")
    parser.add_argument("--max-sessions", type=int, default=8, help="ramp stops here")
    parser.add_argument("--tracking", type=int, default=os.cpu_count() or 2,
                        help="tracking instances (default: one per core)")
    parser.add_argument("--warmup-seconds", type=float, default=60.0,
                        help="soak time before the memory baseline, added to --minutes (default 60)")
    parser.add_argument("--no-ramp", action="store_true", help="skip the capacity search")
    args = parser.parse_args(argv)
    if not VIDEO.is_file():
        print(f"skipped: {VIDEO} not found (../shared is absent)")
        return 0
    frames = encode_video(VIDEO, n=300)
    result: dict = {"video": "liveportrait/d3.mp4 (512x512, 30 fps), JPEG quality 80", "fps": FPS,
                    "tracking_instances": args.tracking,
                    "load_average_1m_at_start": round(os.getloadavg()[0], 2),
                    "command": "python -m bench.soak " + " ".join(argv if argv is not None else sys.argv[1:]),
                    "short_run": args.minutes < 10.0}  # the soak is 10 minutes
    with tempfile.TemporaryDirectory() as tmp:
        rig = LiveRig(Path(tmp), args.tracking)
        try:
            rig.run(1, frames, 2.0)  # warm every process before anything is measured
            if not args.no_ramp:
                best, trials = ramp(rig, frames, args.ramp_seconds, args.max_sessions)
                result["ramp"] = {"step_s": args.ramp_seconds, "trials": trials,
                                  "largest_n_holding_25_fps": best}
            n = args.sessions or max(1, result.get("ramp", {}).get("largest_n_holding_25_fps", 1))
            memory = MemorySampler(rig.pids(), rig.stack.live_r, args.warmup_seconds)
            memory.start()  # its samples stop before the sessions end: an idle end is not the soak
            threading.Timer(args.warmup_seconds + args.minutes * 60 - 1.0, memory.stopped.set).start()
            reports, seconds = rig.run(n, frames, args.warmup_seconds + args.minutes * 60)
            memory.stopped.set()
            memory.join()
            result["soak"] = {**combined(reports, seconds),
                              "duration_s_requested": args.warmup_seconds + args.minutes * 60,
                              "memory_window_s": args.minutes * 60,
                              "per_session": [session_summary(r) for r in reports],
                              "memory": memory.report(), "cpu": rig.last_cpu}
        finally:
            rig.close()
    soak = result["soak"]
    result["load_average_1m_at_end"] = round(os.getloadavg()[0], 2)
    result["acceptance"] = {
        "every_session_ge_25_fps": soak["results_per_s_min_session"] >= HOLD_FPS,
        "memory_growth_le_10pct": all(m["growth"] <= MAX_GROWTH for m in soak["memory"]["processes"].values()),
    }
    path = write_result("soak", result)
    print("soak:", {k: v for k, v in soak.items() if k != "per_session"}, flush=True)
    print("acceptance:", result["acceptance"], "->", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
