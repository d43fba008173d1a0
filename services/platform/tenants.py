"""API keys mapped to tenants, and a per-key request rate limit kept in Redis.

Keys come from a setting of the form "key1:tenantA,key2:tenantB". In development, when none
are configured, the gateway uses a random key made for its data folder on the first run (see
services.common.settings; printed by `make run`); there is no built-in key, and outside
development keys must be configured (the old well-known development key is refused there).
"""

from __future__ import annotations

import hashlib
import hmac
import re
import time

import redis

from services.platform.keys import rate_key

DEV_TENANT = "dev"
WELL_KNOWN_KEYS = ("mm-dev-key",)  # shipped as a default by earlier versions: never accepted


class KeyConfigError(ValueError):
    """The API-key setting is malformed or unsafe for the environment."""


def parse_api_keys(spec: str | None, env: str = "development") -> dict[str, str]:
    """{api key: tenant} from "key:tenant,..." ({} when empty in development: the caller adds
    the data folder's development key)."""
    keys: dict[str, str] = {}
    for item in (spec or "").split(","):
        item = item.strip()
        if not item:
            continue
        key, sep, tenant = item.partition(":")
        key, tenant = key.strip(), tenant.strip()
        if not sep or not key or not tenant:
            raise KeyConfigError(f"MM_API_KEYS entry {item!r} is not of the form key:tenant")
        if not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", tenant):
            raise KeyConfigError(f"MM_API_KEYS tenant {tenant[:70]!r}: use 1-64 of A-Z a-z 0-9 _ . -")
        if key in WELL_KNOWN_KEYS:
            raise KeyConfigError(f"the well-known key {key!r} is refused; choose a random one")
        keys[key] = tenant
    if env != "development":
        if not keys:
            raise KeyConfigError(f"MM_API_KEYS must be set when MM_ENV={env} (only development has a default key)")
        short = [t for k, t in keys.items() if len(k) < 16]
        if short:
            raise KeyConfigError(f"API keys for {short} are shorter than 16 characters")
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
