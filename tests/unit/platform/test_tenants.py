"""API-key parsing, the development key's refusal in production, constant-time lookup, rate limit."""

from __future__ import annotations

import pytest

from services.platform.tenants import (
    WELL_KNOWN_KEYS,
    ApiKeys,
    KeyConfigError,
    RateLimiter,
    parse_api_keys,
)


def test_keys_map_to_tenants_and_the_dev_key_is_only_a_development_default():
    assert parse_api_keys("k1:alpha, k2:beta") == {"k1": "alpha", "k2": "beta"}
    assert parse_api_keys(None) == {}  # no built-in key: the gateway makes one per data folder
    with pytest.raises(KeyConfigError, match="must be set"):
        parse_api_keys(None, env="production")
    for env in ("production", "development"):
        with pytest.raises(KeyConfigError, match="refused"):
            parse_api_keys(f"{WELL_KNOWN_KEYS[0]}:x", env=env)
    with pytest.raises(KeyConfigError, match="shorter than 16"):
        parse_api_keys("short:x", env="production")
    assert parse_api_keys("a-long-enough-key-123:x", env="production") == {"a-long-enough-key-123": "x"}
    for bad in ("nokey", ":tenant", "key:", "key:a:jobs", "key:a/b"):
        with pytest.raises(KeyConfigError, match="key:tenant|tenant"):
            parse_api_keys(bad)


def test_lookup():
    keys = ApiKeys({"k1": "alpha", "k2": "beta"})
    assert (keys.tenant_for("k1"), keys.tenant_for("k2")) == ("alpha", "beta")
    assert keys.tenant_for("k3") is None and keys.tenant_for("") is None and keys.tenant_for(None) is None


def test_rate_limiter_counts_per_key_in_redis(r):
    limiter = RateLimiter(r, limit=2, window_s=60)
    assert [limiter.hit("k")[0] for _ in range(3)] == [True, True, False]
    assert limiter.hit("other")[0]
    assert 0 < limiter.hit("k")[1] <= 60
    assert RateLimiter(r, limit=0).hit("k") == (True, 0)
