"""Live path benchmark: `python -m bench.live` -> bench/results/live.json.

1. bus: round trip of a 30 kB message through Redis Streams, pub/sub and lists (bench.live_bus).
2. steps: per-frame time of each named step, in process, one thread, on a real video.
3. followed downscale: the clip sent as a client following max_downscale sends it, against full
   size (bytes, decode time, landmark shift); vertices: float16 vs float32 result size and error
   on real tracked meshes.
4. sessions: the real gateway, Redis and tracking processes on loopback; one session streaming
   the video at 30 fps, then 4 and 8 at once (two tracking instances, one per core), then one at
   120 fps to show dropping. Frame-to-result latency is measured by the client (send -> result);
   each run's CPU per result is split by process, and the two instances' shares of the load.
Acceptance: 1 session >= 29 results/s, p95 <= 40 ms; 4 sessions >= 25 results/s each; 8 sessions
>= 25 results/s each, p95 <= 80 ms, <= 8 ms CPU per result over the services, each tracking
instance within 20 % of the mean.
"""

from __future__ import annotations

import os

# As the live services do (services/tracking/__main__.py): one BLAS thread per frame.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import asyncio  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from bench.common import write_result  # noqa: E402
from bench.loadgen import (  # noqa: E402
    SessionReport,
    encode_video,
    frame_message,
    stream,
    with_ticket,
)
from magicmirror.live.wire import decode_vertices  # noqa: E402
from magicmirror.proto_gen import live_pb2 as pb  # noqa: E402
from magicmirror.settings import get_settings  # noqa: E402

VIDEO = Path(__file__).resolve().parents[2] / "shared/fixtures/faces/videos/liveportrait/d3.mp4"
SECONDS = float(os.environ.get("MM_BENCH_LIVE_SECONDS", "10"))


class CpuMeter:
    """CPU seconds of the calling thread spent in named calls, by wrapping bound methods of the
    objects a pipeline uses (a bench-only probe). The models run single-threaded, in the caller."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def wrap(self, obj, method: str, stage: str) -> None:
        inner = getattr(obj, method)

        def timed(*args, **kwargs):
            t0 = time.thread_time()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds[stage] = self.seconds.get(stage, 0.0) + time.thread_time() - t0

        setattr(obj, method, timed)

    def take(self) -> dict[str, float]:
        out, self.seconds = self.seconds, {}
        return out


def step_timings(frames) -> dict:
    """Median ms of each step over the clip, in process, single-threaded models: wall time as the
    results report it, and the mean CPU ms per frame of each stage; `messages` is the rest of the
    frame's thread (protobuf in and out, drop policy), `refit_thread` the calibration's refit
    (a thread of its own over the session's first second)."""
    from magicmirror.facemodel.arkit import ArkitMap
    from magicmirror.facemodel.library import builtin_blendshapes
    from magicmirror.live import steps as live_steps
    from magicmirror.live.pipeline import TrackingPipeline
    from magicmirror.perception import VideoFaceTracker, create_landmarker
    from magicmirror.tracking.tracker import Tracker
    from services.common.settings import LiveServiceSettings
    from services.tracking.main import make_translator, warm_up

    cv2.setNumThreads(1)  # as services.tracking.main does
    model = builtin_blendshapes()
    translate = make_translator(model, LiveServiceSettings(threads=1))
    landmarker = create_landmarker(get_settings().model_dir, threads=1)
    warm_up(landmarker)
    meter = CpuMeter()
    meter.wrap(landmarker, "landmarks_in_roi", "landmarks")
    meter.wrap(landmarker, "find_faces", "detect")
    if landmarker.eyes is not None:
        meter.wrap(landmarker.eyes, "eye", "eye")
    meter.wrap(live_steps, "decode_frame", "decode")
    meter.wrap(live_steps, "fill_result", "encode")
    meter.wrap(live_steps, "regular_vertices", "rig")
    pipeline = TrackingPipeline(model, VideoFaceTracker(landmarker), Tracker(model), translate,
                                pb.VERTEX_FLOAT16)
    meter.wrap(pipeline, "translate", "translate")
    rig = ArkitMap.of(model.names)
    rows, handle_ms, meshes, cpu = [], [], [], []
    for i, (jpeg, w, h) in enumerate(frames):
        entry = pb.BusInput(index=i + 1, received_ts_ms=time.time() * 1000,
                            message=pb.ClientMessage.FromString(frame_message(i + 1, jpeg, w, h)))
        bus_entry = entry.SerializeToString()
        c0, p0, t0 = time.thread_time(), time.process_time(), time.perf_counter()
        (_, payload), = pipeline.handle([bus_entry])
        handle_ms.append((time.perf_counter() - t0) * 1e3)
        thread, whole = time.thread_time() - c0, time.process_time() - p0
        stages = meter.take()
        stages["messages"] = max(thread - sum(stages.values()), 0.0)
        stages["refit_thread"] = max(whole - thread, 0.0)
        stages["whole_frame"] = whole
        if pipeline.driver is not None and i == 0:
            meter.wrap(pipeline.driver, "track", "fit")
        r = pb.ServerMessage.FromString(payload).result
        t = r.timings
        rows.append([t.decode_ms, t.landmarks_ms, t.track_ms - t.landmarks_ms, t.translate_ms])
        cpu.append(stages)
        if not r.lost:  # the rig's mesh for the result's Apple-52 weights
            meshes.append(model.evaluate(rig.weights_from_apple(np.array(r.weights, np.float32))))
    med = np.median(np.array(rows[10:]), axis=0)
    names = sorted({k for c in cpu for k in c})
    cpu_ms = {k: round(float(np.mean([c.get(k, 0.0) for c in cpu[10:]])) * 1e3, 3) for k in names}
    return {
        "frames": len(frames), "translator": translate is not None,
        "decode_ms": round(float(med[0]), 2), "landmarks_ms": round(float(med[1]), 2),
        "pose_and_weights_ms": round(float(med[2]), 2), "translate_ms": round(float(med[3]), 3),
        "whole_frame_ms": round(float(np.median(handle_ms[10:])), 2),
        "whole_frame_p95_ms": round(float(np.percentile(handle_ms[10:], 95)), 2),
        "cpu_ms_mean_per_frame": cpu_ms,
    }, meshes


def followed_downscale(frames) -> dict:
    """The clip as a client that follows max_downscale sends it, against full-size frames, in
    process: the factors offered, bytes and decode time a frame, and how far the landmarks move
    (mean and p95 of the per-frame mean distance, in % of the inter-ocular distance)."""
    from bench.loadgen import downscaled
    from magicmirror.live.wire import downscale_level
    from magicmirror.perception import VideoFaceTracker, create_landmarker
    from magicmirror.tracking.landmark_sets import interocular

    landmarker = create_landmarker(get_settings().model_dir, threads=1)
    runs = {}
    for follow in (False, True):
        tracker, factor, rows = VideoFaceTracker(landmarker), 1.0, []
        for jpeg, w, h in frames:
            image, iw, _ = downscaled(jpeg, w, h, factor) if factor > 1.0 else (jpeg, w, h)
            t0 = time.thread_time()
            rgb = cv2.imdecode(np.frombuffer(image, np.uint8), cv2.IMREAD_COLOR_RGB)
            decode = time.thread_time() - t0
            faces = tracker.process(rgb, w / iw)
            rows.append((factor, len(image), decode, faces[0].landmarks[:, :2] if faces else None))
            factor = downscale_level(tracker.max_scale()) if follow else 1.0
        runs[follow] = rows
    diff = [float(np.linalg.norm(a[3] - b[3], axis=1).mean() / interocular(b[3]) * 100)
            for a, b in zip(runs[True], runs[False], strict=True) if a[3] is not None and b[3] is not None]
    return {"factor_median": float(np.median([r[0] for r in runs[True]])),
            **{f"{k}_bytes": int(np.mean([r[1] for r in runs[f]])) for k, f in (("full", False), ("followed", True))},
            **{f"{k}_decode_ms": round(float(np.mean([r[2] for r in runs[f]])) * 1e3, 3)
               for k, f in (("full", False), ("followed", True))},
            "landmark_shift_iod_pct_mean": round(float(np.mean(diff)), 3),
            "landmark_shift_iod_pct_p95": round(float(np.percentile(diff, 95)), 3)}


def vertex_encodings(meshes) -> dict:
    from magicmirror.live.wire import encode_vertices

    v = np.stack(meshes).astype(np.float32)
    err = [np.abs(decode_vertices(encode_vertices(m, pb.VERTEX_FLOAT16), pb.VERTEX_FLOAT16) - m)
           for m in v]
    err = np.stack(err)
    return {"n_vertices": int(v.shape[1]), "float32_bytes": int(v.shape[1] * 12),
            "float16_bytes": int(v.shape[1] * 6), "float16_max_error_cm": float(err.max()),
            "float16_mean_error_cm": float(err.mean()), "mesh_extent_cm": float(np.ptp(v[..., 0]))}


def summary(report: SessionReport) -> dict:
    return {"sent": report.sent, "results": len(report.results),
            "results_per_s": round(report.results_per_s, 2),
            "p50_ms": round(report.latency_ms(50), 1), "p95_ms": round(report.latency_ms(95), 1),
            "p99_ms": round(report.latency_ms(99), 1), "dropped": report.dropped,
            "lost_face": sum(r.lost for r in report.results),
            "server_total_ms_p50": round(float(np.median([r.timings.total_ms for r in report.results]))
                                         if report.results else float("nan"), 1),
            "errors": [e.message for e in report.errors][:3]}


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_accounting(used: dict[str, float], seconds: float, results: int) -> dict:
    """Cores each process used (CPU seconds `used` over `seconds`) and the CPU cost of one result:
    over the services (gateway, Redis, tracking), the load-generating client (the browser's part)
    apart.
    On a machine shared with other jobs this says how many sessions the code could carry on two
    idle cores, whatever share of the CPU this run happened to get."""
    per_result = {k: round(v / max(results, 1) * 1e3, 2) for k, v in used.items()}
    services_ms = sum(v for k, v in used.items() if k != "client") / max(results, 1) * 1e3
    tracking = [v for k, v in used.items() if k.startswith("tracking")]
    return {"cores_used": {k: round(v / seconds, 3) for k, v in used.items()},
            "cpu_ms_per_result": per_result,
            "cpu_ms_per_result_services": round(services_ms, 2),
            "cpu_ms_per_result_all_processes": round(sum(used.values()) / max(results, 1) * 1e3, 2),
            "results_per_s_two_idle_cores_estimate": round(2000.0 / max(services_ms, 1e-6), 1),
            "tracking_share_of_mean": [round(v / (sum(tracking) / len(tracking)), 3) for v in tracking]
            if tracking and sum(tracking) > 0 else []}


async def sessions(urls: list[str], frames, fps: float) -> list[SessionReport]:
    return await asyncio.gather(*(stream(u, frames, fps) for u in urls))


async def measured_sessions(urls: list[str], frames, fps: float, pids: dict[str, int],
                            warm_s: float = 3.0) -> tuple[list[SessionReport], dict]:
    """`sessions`, with the processes' CPU per result over the steady part: from `warm_s` after
    the start (each session's calibration refit and translator set-up are done) until the frames
    run out; the start-up is what a session pays once, not per result."""
    async def window() -> tuple[float, float, dict[str, float], dict[str, float]]:
        await asyncio.sleep(warm_s)
        t0, before = time.perf_counter(), {k: cpu_seconds(p) for k, p in pids.items()}
        await asyncio.sleep(len(frames) / fps - warm_s)
        return t0, time.perf_counter(), before, {k: cpu_seconds(p) for k, p in pids.items()}

    *reports, (t0, t1, before, after) = await asyncio.gather(
        *(stream(u, frames, fps) for u in urls), window())
    results = sum(sum(t0 <= t < t1 for t in r.result_times) for r in reports)
    return list(reports), cpu_accounting({k: after[k] - before[k] for k in pids}, t1 - t0, results)


def split_session(stack, make_url, clip) -> dict:
    """One session through a second gateway whose sessions use the translation service."""
    from services.platform.redis_server import free_port
    from tests.integration.conftest import http_ok

    port = free_port()
    translation = stack.start("services.translation", MM_LOG_LEVEL="INFO")
    translation.wait_log("started")
    gateway = stack.start("services.gateway", MM_PORT=str(port), MM_LIVE_TRANSLATION="service",
                          MM_LOG_LEVEL="WARNING")
    gateway.wait_until(http_ok(f"http://127.0.0.1:{port}/readyz"), what="answering /readyz")
    asyncio.run(sessions([make_url(port)], clip[:30], 30))  # warm the translation instance
    report = summary(asyncio.run(sessions([make_url(port)], clip, 30))[0])  # a ticket is spent once
    gateway.stop()
    translation.stop()
    return report


def run_sessions(frames) -> dict:
    from bench.testing_avatar import make_builtin_avatar
    from services.platform.avatars import AvatarState
    from tests.integration.conftest import API_KEYS, TENANTS, Stack

    n = int(SECONDS * 30)
    clip = (frames * (n // len(frames) + 1))[:n]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        stack = Stack(Path(tmp))
        try:
            gateway = stack.start_gateway(MM_LOG_LEVEL="WARNING")
            tracking = [stack.start("services.tracking", MM_LOG_LEVEL="INFO")]
            tracking[0].wait_log("started")

            def url(port: int = stack.port, tenant: str = "a") -> str:
                avatar = make_builtin_avatar(stack.r, stack.storage, TENANTS[tenant], AvatarState.ready)
                return with_ticket(f"ws://127.0.0.1:{port}/v1/avatars/{avatar.avatar_id}/live",
                                   API_KEYS[tenant])

            asyncio.run(sessions([url()], clip[:30], 30))  # warm the processes
            out["one_session_30fps"] = summary(asyncio.run(sessions([url()], clip, 30))[0])
            print("1 session:", out["one_session_30fps"], flush=True)
            out["one_session_30fps_split"] = split_session(stack, url, clip)
            print("1 session, translation as a separate service:", out["one_session_30fps_split"],
                  flush=True)
            tracking.append(stack.start("services.tracking", MM_LOG_LEVEL="INFO"))
            tracking[1].wait_log("started")
            pids = {"gateway": gateway.pid, "redis": stack.redis.process.pid, "client": os.getpid(),
                    **{f"tracking{i}": p.pid for i, p in enumerate(tracking)}}
            for n_sessions in (4, 8):
                # two tenants: one may hold 4 sessions (the gateway's per-tenant cap)
                urls = [url(tenant="ab"[i % 2]) for i in range(n_sessions)]
                reports, cpu = asyncio.run(measured_sessions(urls, clip, 30, pids))
                key = {4: "four", 8: "eight"}[n_sessions]
                out[f"{key}_sessions_30fps"] = [summary(r) for r in reports]
                out[f"{key}_sessions_cpu"] = cpu
                print(f"{n_sessions} sessions:", out[f"{key}_sessions_30fps"],
                      out[f"{key}_sessions_cpu"], flush=True)
            out["one_session_120fps"] = summary(asyncio.run(sessions([url()], clip[: n // 2], 120))[0])
            print("1 session at 120 fps:", out["one_session_120fps"], flush=True)
        finally:
            stack.close()
    return out


def main() -> int:
    from bench.live_bus import compare
    from services.platform.redis_server import EmbeddedRedis

    if not VIDEO.is_file():
        print(f"skipped: {VIDEO} not found (../shared is absent)")
        return 0
    frames = encode_video(VIDEO, n=300)
    result: dict = {"load_average_1m_at_start": round(os.getloadavg()[0], 2),
                    "video": "liveportrait/d3.mp4 (512x512, 30 fps), JPEG quality 80",
                    "mean_frame_bytes": int(np.mean([len(f[0]) for f in frames]))}
    with tempfile.TemporaryDirectory() as d, EmbeddedRedis(Path(d)) as server:
        result["bus_round_trip_30kB"] = compare(server.url)
    print("bus:", result["bus_round_trip_30kB"], flush=True)
    result["steps"], meshes = step_timings(frames[:150])
    print("steps:", result["steps"], flush=True)
    result["followed_downscale"] = followed_downscale(frames[:150])
    print("followed downscale:", result["followed_downscale"], flush=True)
    result["vertices"] = vertex_encodings(meshes)
    print("vertices:", result["vertices"], flush=True)
    result.update(run_sessions(frames))
    result["load_average_1m_at_end"] = round(os.getloadavg()[0], 2)
    one, four, eight = (result[k] for k in ("one_session_30fps", "four_sessions_30fps",
                                            "eight_sessions_30fps"))
    result["acceptance"] = {
        "one_session_results_per_s_ge_29": one["results_per_s"] >= 29,
        "one_session_p95_le_40ms": one["p95_ms"] <= 40,
        "four_sessions_ge_25_each": all(s["results_per_s"] >= 25 for s in four),
        "eight_sessions_ge_25_each_p95_le_80ms": all(s["results_per_s"] >= 25 and s["p95_ms"] <= 80
                                                     for s in eight),
        "cpu_ms_per_result_services_le_8": result["eight_sessions_cpu"]["cpu_ms_per_result_services"] <= 8,
        "tracking_instances_within_20pct_of_mean": all(
            abs(x - 1) <= 0.2 for x in result["eight_sessions_cpu"]["tracking_share_of_mean"]),
    }
    path = write_result("live", result)
    print("acceptance:", result["acceptance"], "->", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
