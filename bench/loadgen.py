"""A live-session client that streams pre-encoded frames at a fixed rate and records results.

Used by the integration tests and bench/live.py (asyncio, many sessions in one process):

    frames = encode_video(path, n=300)                       # [(jpeg bytes, w, h)]
    url = with_ticket(f"ws://{host}/v1/avatars/{avatar_id}/live", api_key)  # no key in the URL
    report = asyncio.run(stream(url, frames, fps=30))        # SessionReport
    report.results_per_s, report.latency_ms(95), report.dropped

Latency is the client's: from just before a frame is sent to the moment its result arrives.
As the browser page does, the client follows each result's max_downscale: the next frames go as
smaller JPEGs of the same camera frame (LiveFrame.frame_width/height), until a result says otherwise.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import cv2
import httpx
import numpy as np
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from magicmirror.proto_gen import live_pb2 as pb


def with_ticket(ws_url: str, api_key: str, timeout_s: float = 10.0) -> str:
    """`ws_url` (ws://host/v1/avatars/<id>/live[?...]) with a fresh one-time ticket for
    `api_key` from POST /v1/live/tickets, so the key itself never travels in a URL."""
    base = ws_url.split("/v1/", 1)[0].replace("ws://", "http://", 1).replace("wss://", "https://", 1)
    reply = httpx.post(f"{base}/v1/live/tickets", headers={"X-API-Key": api_key}, timeout=timeout_s)
    reply.raise_for_status()
    return f"{ws_url}{'&' if '?' in ws_url else '?'}ticket={reply.json()['ticket']}"


def encode_video(path: str | Path, n: int = 300, quality: int = 80,
                 max_side: int = 640) -> list[tuple[bytes, int, int]]:
    """The first n frames of a video as JPEG bytes (longest side at most max_side), looping short
    clips; [(jpeg, width, height)]."""
    cap = cv2.VideoCapture(str(path))
    frames: list[tuple[bytes, int, int]] = []
    while len(frames) < n:
        ok, bgr = cap.read()
        if not ok:
            if not frames:
                raise ValueError(f"{path}: no frames decode")
            frames.extend(frames[: n - len(frames)])
            break
        h, w = bgr.shape[:2]
        scale = min(1.0, max_side / max(h, w))
        if scale < 1.0:
            bgr = cv2.resize(bgr, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
        frames.append((buf.tobytes(), bgr.shape[1], bgr.shape[0]))
    cap.release()
    return frames


def frame_message(seq: int, jpeg: bytes, width: int, height: int, downscale: float = 1.0) -> bytes:
    """A frame of width x height px; downscale > 1 sends it as downscaled()'s smaller JPEG."""
    frame = pb.LiveFrame(seq=seq, capture_ts_ms=int(time.time() * 1000))
    if downscale > 1.0:
        jpeg, w, h = downscaled(jpeg, width, height, downscale)
        frame.image, frame.width, frame.height = jpeg, w, h
        frame.frame_width, frame.frame_height = width, height
    else:
        frame.image, frame.width, frame.height = jpeg, width, height
    return pb.ClientMessage(frame=frame).SerializeToString()


@lru_cache(maxsize=4096)
def downscaled(jpeg: bytes, width: int, height: int, factor: float, quality: int = 80) -> tuple[bytes, int, int]:
    """A width x height JPEG reduced by factor (area-averaged, as a browser's canvas draws it),
    re-encoded at quality; cached, since sessions loop over the same clip."""
    w, h = max(1, round(width / factor)), max(1, round(height / factor))
    small = cv2.resize(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR), (w, h),
                       interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return buf.tobytes(), w, h


@dataclass
class SessionReport:
    sent: int = 0
    duration_s: float = 0.0
    start: pb.SessionStart | None = None
    results: list[pb.LiveResult] = field(default_factory=list)
    result_times: list[float] = field(default_factory=list)   # perf_counter at arrival
    latencies_ms: list[float] = field(default_factory=list)
    errors: list[pb.Error] = field(default_factory=list)
    error_times: list[float] = field(default_factory=list)    # perf_counter at arrival
    end: pb.SessionEnd | None = None
    close_code: int | None = None

    @property
    def results_per_s(self) -> float:
        return len(self.results) / self.duration_s if self.duration_s else 0.0

    def latency_ms(self, q: float) -> float:
        return float(np.percentile(self.latencies_ms, q)) if self.latencies_ms else float("nan")

    @property
    def dropped(self) -> int:
        if self.end is not None:
            return int(self.end.dropped)
        return int(self.results[-1].dropped) if self.results else 0

    def largest_gap_s(self) -> float:
        """Longest time between consecutive results (how long a fault interrupted the session)."""
        t = np.asarray(self.result_times)
        return float(np.max(np.diff(t))) if t.size > 1 else float("inf")


async def stream(url: str, frames: list[tuple[bytes, int, int]], fps: float = 30.0,
                 headers: dict[str, str] | None = None, control: pb.LiveControl | None = None,
                 settle_s: float = 0.5, wait_start_s: float = 10.0,
                 follow_downscale: bool = True) -> SessionReport:
    """Open a session, wait for SessionStart, send `frames` at `fps` (fps <= 0: as fast as the
    socket takes them), wait `settle_s` for the last results, close; the report of it all.
    follow_downscale: send each frame reduced by the last result's max_downscale (the page does)."""
    report = SessionReport()
    sent_at: dict[int, float] = {}
    # No permessage-deflate: JPEG frames do not compress (21.6 -> 21.5 kB) and deflating one
    # costs 0.8 ms of the client's CPU.
    async with connect(url, additional_headers=headers, max_size=2**24, compression=None) as ws:
        started = asyncio.Event()
        receiver = asyncio.create_task(_receive(ws, report, sent_at, started))
        try:
            await asyncio.wait_for(started.wait(), wait_start_s)
        except TimeoutError:
            pass
        if control is not None and not receiver.done():
            await ws.send(pb.ClientMessage(control=control).SerializeToString())
        t0 = time.perf_counter()
        for i, (jpeg, w, h) in enumerate(frames):
            if receiver.done():
                break
            if fps > 0:
                delay = t0 + i / fps - time.perf_counter()
                if delay > 0:
                    await asyncio.sleep(delay)
            seq = i + 1
            factor = report.results[-1].max_downscale if report.results and follow_downscale else 1.0
            sent_at[seq] = time.perf_counter()
            try:
                await ws.send(frame_message(seq, jpeg, w, h, factor))
            except ConnectionClosed:  # the server ended the session; the receiver has why
                break
            report.sent += 1
        await asyncio.sleep(settle_s)
        report.duration_s = time.perf_counter() - t0 - settle_s
        await ws.close()
        await asyncio.wait_for(receiver, 5.0)
    return report


async def _receive(ws, report: SessionReport, sent_at: dict[int, float], started: asyncio.Event) -> None:
    try:
        async for data in ws:
            now = time.perf_counter()
            msg = pb.ServerMessage.FromString(data)
            kind = msg.WhichOneof("msg")
            if kind == "start":
                report.start = msg.start
                started.set()
            elif kind == "result":
                report.results.append(msg.result)
                report.result_times.append(now)
                if msg.result.seq in sent_at:
                    report.latencies_ms.append((now - sent_at[msg.result.seq]) * 1e3)
            elif kind == "error":
                report.errors.append(msg.error)
                report.error_times.append(now)
            elif kind == "end":
                report.end = msg.end
    except Exception:  # connection closed by the server: the report says what arrived
        pass
    report.close_code = ws.close_code
    started.set()
