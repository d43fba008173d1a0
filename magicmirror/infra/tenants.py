"""API keys mapped to tenants, and a per-key request rate limit kept in Redis.

Keys come from a setting of the form "key1:tenantA,key2:tenantB". In development, when none
are configured, one well-known development key is accepted (printed by `make run`); outside
development that default is refused, so a production deployment must configure its own keys.
"""

from __future__ import annotations

import hashlib
import hmac
import time

import redis

from magicmirror.infra.keys import rate_key

DEV_API_KEY = "mm-dev-key"
DEV_TENANT = "dev"


class KeyConfigError(ValueError):
    """The API-key setting is malformed or unsafe for the environment."""


def parse_api_keys(spec: str | None, env: str = "development") -> dict[str, str]:
    """{api key: tenant} from "key:tenant,..."; the development key when empty in development."""
    keys: dict[str, str] = {}
    for item in (spec or "").split(","):
        item = item.strip()
        if not item:
            continue
        key, sep, tenant = item.partition(":")
        key, tenant = key.strip(), tenant.strip()
        if not sep or not key or not tenant:
            raise KeyConfigError(f"MM_API_KEYS entry {item!r} is not of the form key:tenant")
        keys[key] = tenant
    if env != "development":
        if not keys:
            raise KeyConfigError(f"MM_API_KEYS must be set when MM_ENV={env} (only development has a default key)")
        if DEV_API_KEY in keys:
            raise KeyConfigError(f"the development key {DEV_API_KEY!r} is refused when MM_ENV={env}")
        short = [t for k, t in keys.items() if len(k) < 16]
        if short:
            raise KeyConfigError(f"API keys for {short} are shorter than 16 characters")
    elif not keys:
        keys[DEV_API_KEY] = DEV_TENANT
    return keys


class ApiKeys:
    """Constant-time lookup of a presented key."""

    def __init__(self, keys: dict[str, str]) -> None:
        self._digests = {hashlib.sha256(k.encode()).digest(): t for k, t in keys.items()}

    def tenant_for(self, presented: str | None) -> str | None:
        if not presented:
            return None
        digest = hashlib.sha256(presented.encode()).digest()
        found = None
        for known, tenant in self._digests.items():
            if hmac.compare_digest(known, digest):
                found = tenant
        return found


class RateLimiter:
    """At most `limit` requests per `window_s` per key (fixed window, counted in Redis so that
    several gateway instances share one budget). `limit <= 0` disables it."""

    def __init__(self, client: redis.Redis, limit: int, window_s: int = 60) -> None:
        self.r, self.limit, self.window_s = client, limit, window_s

    def hit(self, key_id: str) -> tuple[bool, int]:
        """(allowed, seconds until the window resets)."""
        if self.limit <= 0:
            return True, 0
        window = int(time.time() // self.window_s)
        name = rate_key(hashlib.sha256(key_id.encode()).hexdigest()[:16], window)
        pipe = self.r.pipeline()
        pipe.incr(name)
        pipe.expire(name, self.window_s + 1)
        count = int(pipe.execute()[0])
        reset = self.window_s - int(time.time()) % self.window_s
        return count <= self.limit, reset
