"""Redis connections with bounded retry and exponential backoff, and a backoff helper for loops.

Every service gets its client from `connect()`: a command that meets a dropped connection is
retried a few times with jittered exponential backoff (redis-py's Retry), and a loop that keeps
failing waits with `Backoff` so a Redis outage never becomes a busy loop.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass, field

import redis
from redis.backoff import ExponentialWithJitterBackoff
from redis.retry import Retry

# Errors that mean "Redis is not reachable right now" (as opposed to a bad command).
UNAVAILABLE = (redis.ConnectionError, redis.TimeoutError, redis.BusyLoadingError, ConnectionError, OSError)


def connect(url: str, *, retries: int = 3, socket_timeout_s: float | None = 5.0,
            decode_responses: bool = True) -> redis.Redis:
    """A client for `url` that retries each command `retries` times with backoff (cap 1 s)."""
    return redis.Redis.from_url(
        url,
        decode_responses=decode_responses,
        socket_connect_timeout=2.0,
        socket_timeout=socket_timeout_s,
        health_check_interval=15,
        retry=Retry(ExponentialWithJitterBackoff(cap=1.0, base=0.05), retries),
        retry_on_error=[redis.ConnectionError, redis.TimeoutError, redis.BusyLoadingError],
    )


@dataclass
class Backoff:
    """Exponential backoff with full jitter: `wait()` sleeps base·2^n (capped), `reset()` on success."""

    base_s: float = 0.1
    cap_s: float = 5.0
    failures: int = field(default=0, init=False)

    def next_delay(self) -> float:
        ceiling = min(self.cap_s, self.base_s * (2 ** self.failures))
        self.failures += 1
        return ceiling / 2 + random.uniform(0, ceiling / 2)

    def wait(self) -> float:
        delay = self.next_delay()
        time.sleep(delay)
        return delay

    def reset(self) -> None:
        self.failures = 0


def wait_for_redis(url: str, timeout_s: float = 30.0) -> redis.Redis:
    """Connect to `url`, waiting with backoff until it answers PING (TimeoutError after timeout_s)."""
    client = connect(url, retries=0)
    backoff = Backoff(base_s=0.05, cap_s=1.0)
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            client.ping()
            return client
        except UNAVAILABLE as exc:
            if time.monotonic() + backoff.base_s > deadline:
                raise TimeoutError(f"Redis at {url} did not answer within {timeout_s} s: {exc}") from exc
            backoff.wait()
