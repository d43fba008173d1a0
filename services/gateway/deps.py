"""The dependencies routes get injected: settings, Redis-backed stores, storage, the caller's tenant."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Annotated

import redis
import redis.asyncio as aioredis
from fastapi import Depends, Request
from fastapi.security import APIKeyHeader

from services.common.settings import GatewaySettings
from services.gateway.errors import RateLimited, Unauthorized
from services.gateway.security import client_address, key_refusal
from services.platform.avatars import AvatarStore
from services.platform.queue import JobQueue
from services.platform.storage import LocalStorage
from services.platform.tenants import ApiKeys, RateLimiter


@dataclass
class Services:
    """Built once per app (in the lifespan) and shared by every request."""

    settings: GatewaySettings
    redis: redis.Redis
    live_redis: redis.Redis  # the live bus's (the same client when LIVE_REDIS_URL is unset)
    aredis: aioredis.Redis  # for long waits (server-sent events) that must not hold a thread
    queue: JobQueue
    avatars: AvatarStore
    storage: LocalStorage
    keys: ApiKeys
    rate: RateLimiter
    # The memory budget of image checks: at most this many photos decode at once, whatever the
    # number of concurrent requests (each decode is at most VALIDATION_SIDE² pixels for a JPEG).
    decode_slots: threading.BoundedSemaphore = field(default_factory=lambda: threading.BoundedSemaphore(2))


def get_services(request: Request) -> Services:
    return request.app.state.services


api_key_header = APIKeyHeader(name="X-API-Key", auto_error=False,
                              description="Your API key; each key belongs to one tenant.")


def get_tenant(request: Request, services: Annotated[Services, Depends(get_services)],
               api_key: Annotated[str | None, Depends(api_key_header)]) -> str:
    """The caller's tenant (401 without a valid key; 429 after too many failed keys from the
    client's address, or over the per-key request rate)."""
    refusal = key_refusal(services.keys, request.app.state.auth_throttle,
                          client_address(request.scope), api_key)
    if refusal is not None:
        status, detail, headers = refusal
        raise (Unauthorized(detail) if status == 401 else RateLimited(detail, headers=headers))
    tenant = services.keys.tenant_for(api_key)
    allowed, reset_s = services.rate.hit(api_key)
    if not allowed:
        raise RateLimited(
            f"more than {services.rate.limit} requests in {services.rate.window_s} s with this key; "
            f"retry in {reset_s} s", headers={"Retry-After": str(reset_s)})
    return tenant


ServicesDep = Annotated[Services, Depends(get_services)]
TenantDep = Annotated[str, Depends(get_tenant)]
