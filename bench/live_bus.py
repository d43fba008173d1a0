"""Round-trip latency of the Redis mechanisms a live session could use (loopback, real Redis).

An echo process relays each message back; the main process sends a frame-sized payload
(30 kB: a 640x480 JPEG) and waits for the echo, sequentially, for Streams (XADD MAXLEN ~ +
XREAD BLOCK), pub/sub (PUBLISH + subscriber) and lists (LPUSH + BRPOP). Used by bench/live.py.
"""

from __future__ import annotations

import multiprocessing as mp
import time

import numpy as np
import redis

PAYLOAD = 30_000


def _echo(url: str, mechanism: str, ready) -> None:
    r = redis.Redis.from_url(url)
    if mechanism == "streams":
        last = "0-0"
        ready.set()
        while True:
            reply = r.xread({"b:in": last}, count=32, block=1000)
            if not reply:
                continue
            for eid, fields in reply[0][1]:
                last = eid
                if fields[b"m"] == b"stop":
                    return
                r.xadd("b:out", {b"m": fields[b"m"]}, maxlen=32, approximate=True)
    elif mechanism == "pubsub":
        p = r.pubsub()
        p.subscribe("b:in")
        p.get_message(timeout=1)  # the subscribe confirmation
        ready.set()
        while True:
            msg = p.get_message(timeout=1)
            if msg is None or msg["type"] != "message":
                continue
            if msg["data"] == b"stop":
                return
            r.publish("b:out", msg["data"])
    else:
        ready.set()
        while True:
            item = r.brpop(["b:in"], timeout=1)
            if item is None:
                continue
            if item[1] == b"stop":
                return
            r.lpush("b:out", item[1])


def round_trips(url: str, mechanism: str, n: int = 300) -> np.ndarray:
    """n sequential round trips through an echo process -> (n,) milliseconds."""
    r = redis.Redis.from_url(url)
    r.delete("b:in", "b:out")
    ready = mp.get_context("spawn").Event()
    proc = mp.get_context("spawn").Process(target=_echo, args=(url, mechanism, ready), daemon=True)
    proc.start()
    ready.wait(20)
    payload = np.random.default_rng(0).bytes(PAYLOAD)
    times = np.empty(n)
    sub = None
    if mechanism == "pubsub":
        sub = r.pubsub()
        sub.subscribe("b:out")
        sub.get_message(timeout=1)
    last = "0-0"
    for i in range(n):
        t0 = time.perf_counter()
        if mechanism == "streams":
            r.xadd("b:in", {b"m": payload}, maxlen=32, approximate=True)
            reply = r.xread({"b:out": last}, count=1, block=2000)
            last = reply[0][1][0][0]
        elif mechanism == "pubsub":
            r.publish("b:in", payload)
            while (msg := sub.get_message(timeout=2)) is not None and msg["type"] != "message":
                pass
        else:
            r.lpush("b:in", payload)
            r.brpop(["b:out"], timeout=2)
        times[i] = (time.perf_counter() - t0) * 1e3
    if mechanism == "streams":
        r.xadd("b:in", {b"m": b"stop"})
    elif mechanism == "pubsub":
        r.publish("b:in", b"stop")
    else:
        r.lpush("b:in", b"stop")
    proc.join(5)
    return times[20:]


def compare(url: str, n: int = 300) -> dict[str, dict[str, float]]:
    out = {}
    for mechanism in ("streams", "pubsub", "lists"):
        t = round_trips(url, mechanism, n)
        out[mechanism] = {"p50_ms": round(float(np.median(t)), 3),
                          "p95_ms": round(float(np.percentile(t, 95)), 3)}
    return out


if __name__ == "__main__":
    import tempfile

    from services.platform.redis_server import EmbeddedRedis
    with tempfile.TemporaryDirectory() as d, EmbeddedRedis(d) as server:
        print(compare(server.url))
