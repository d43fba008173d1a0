"""The gateway app factory: wires settings, Redis, storage and routes; nothing runs at import."""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

import redis.asyncio as aioredis
from fastapi import FastAPI
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from services.common.settings import GatewaySettings
from services.gateway.deps import Services
from services.gateway.errors import install_error_handlers
from services.gateway.routes import (
    animation,
    avatars,
    docs,
    health,
    jobs,
    limits,
    live,
    metrics,
    photos,
    videos,
)
from services.gateway.schemas import MAX_TAKE_BYTES
from services.gateway.security import AuthFirst, AuthThrottle, SecurityHeaders
from services.gateway.uploads import BodyLimit
from services.platform.avatars import AvatarStore
from services.platform.connection import connect
from services.platform.queue import JobQueue
from services.platform.storage import LocalStorage
from services.platform.tenants import ApiKeys, RateLimiter

log = logging.getLogger("services.gateway")
MB = 1_000_000


def build_services(settings: GatewaySettings) -> Services:
    client = connect(settings.require_redis_url())
    aclient = aioredis.from_url(settings.require_redis_url(), decode_responses=True,
                                socket_connect_timeout=2.0)
    live = connect(settings.live_redis_url) if settings.live_redis_url else client
    return Services(
        settings=settings, redis=client, live_redis=live, aredis=aclient,
        queue=JobQueue(client, settings.queue_name, settings.visibility_timeout_s),
        avatars=AvatarStore(client), storage=LocalStorage(settings.storage_dir),
        keys=ApiKeys(settings.key_map()),
        rate=RateLimiter(client, settings.limits.requests_per_minute, 60),
    )


def body_limit_for(settings: GatewaySettings):
    limits = settings.limits

    def limit(path: str) -> int:
        if path.endswith("/videos"):
            return limits.max_video_bytes + MB
        if path.endswith("/animation"):
            return MAX_TAKE_BYTES
        if path == "/v1/avatars":
            return limits.max_photos * limits.max_photo_bytes + MB
        if path == "/v1/photos/check":
            return limits.max_photo_bytes + MB
        return MB

    return limit


def api_description(settings: GatewaySettings) -> str:
    """The OpenAPI description: authentication, errors and the limits this deployment enforces."""
    lim = settings.limits
    return f"""Photos and video to an animated, textured 3D caricature.

**Authentication**: every `/v1` call needs an `X-API-Key` header. Each key belongs to one tenant;
avatars and jobs of other tenants answer 404, a missing or unknown key 401.

**Errors**: `{{"detail": "<what is wrong and what to do>"}}` — 401 key, 404 unknown id, 409 not
ready yet, 413 too large or too many, 422 unusable input, 429 rate limit (see `Retry-After`),
503 the job store is unavailable (retry), 507 storage is full or unwritable.

**Limits** (MM_LIMIT_* settings):

| limit | value |
|---|---|
| photos per avatar | {lim.min_photos}–{lim.max_photos} |
| bytes per photo | {lim.max_photo_bytes:,} |
| pixels per photo | {settings.max_photo_pixels:,} |
| bytes per video | {lim.max_video_bytes:,} |
| video length | {lim.max_video_seconds:g} s |
| pixels per video frame | {lim.max_video_pixels:,} |
| requests per minute per key | {lim.requests_per_minute or "unlimited"} |
| failed API-key checks per minute per client address | {lim.auth_failures_per_minute or "unlimited"} |

Jobs report `state` (queued, running, done, failed), `stage` and `progress`; follow them with
`GET /v1/jobs/{{id}}/events` (server-sent events, resumable with `Last-Event-ID`)."""


def create_app(settings: GatewaySettings, services: Services | None = None) -> FastAPI:
    @asynccontextmanager
    async def lifespan(app: FastAPI):
        app.state.services = services or build_services(settings)
        log.info("gateway ready on http://%s:%d (data in %s)", settings.host, settings.port, settings.data_dir)
        yield
        app.state.services.redis.close()
        if app.state.services.live_redis is not app.state.services.redis:
            app.state.services.live_redis.close()
        await app.state.services.aredis.aclose()

    # /docs and /redoc are served from local assets (routes/docs.py), not FastAPI's CDN pages.
    app = FastAPI(title="Magic Mirror", version="0.1.0", lifespan=lifespan,
                  description=api_description(settings), docs_url=None, redoc_url=None)
    app.state.settings = settings
    app.state.metrics = metrics.Metrics()
    install_error_handlers(app)
    app.middleware("http")(app.state.metrics.middleware)
    app.add_middleware(BodyLimit, limit_for=body_limit_for(settings))
    app.state.auth_throttle = AuthThrottle(settings.limits.auth_failures_per_minute, 60.0)
    app.add_middleware(AuthFirst)  # outside BodyLimit: a refused request's body is never read
    app.add_middleware(SecurityHeaders)  # outermost: on every answer, refusals included
    for module in (health, metrics, avatars, animation, videos, photos, jobs, limits, docs, live):
        app.include_router(module.router)
    _serve_web_client(app, settings)
    return app


def _serve_web_client(app: FastAPI, settings: GatewaySettings) -> None:
    if (settings.web_dist / "index.html").is_file():
        app.mount("/", StaticFiles(directory=settings.web_dist, html=True), name="web")
        return

    @app.get("/", include_in_schema=False)
    def root() -> JSONResponse:
        return JSONResponse({"service": "magicmirror gateway", "docs": "/docs",
                             "web_client": "not built (run `make web`)"})
