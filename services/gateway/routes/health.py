"""Liveness (/healthz: the process answers) and readiness (/readyz: Redis, the live bus's Redis
when it is a separate one, and storage usable)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from services.gateway.deps import ServicesDep
from services.platform.connection import UNAVAILABLE

router = APIRouter(tags=["health"])


@router.get("/healthz", summary="Liveness: the process is up")
def healthz() -> dict:
    return {"status": "ok"}


@router.get("/readyz", summary="Readiness: Redis answers and storage is writable",
            responses={503: {"description": "not ready; the body says which part"}})
def readyz(services: ServicesDep) -> JSONResponse:
    checks: dict[str, str] = {}
    clients = {"redis": services.redis}
    if services.live_redis is not services.redis:
        clients["live_redis"] = services.live_redis
    for name, client in clients.items():
        try:
            client.ping()
            checks[name] = "ok"
        except UNAVAILABLE as exc:
            checks[name] = f"unavailable: {exc}"
    try:
        services.storage.put_bytes("health/readyz", b"ok")
        checks["storage"] = "ok"
    except OSError as exc:
        checks["storage"] = f"unwritable: {exc}"
    ready = all(v == "ok" for v in checks.values())
    return JSONResponse({"ready": ready, "checks": checks}, status_code=200 if ready else 503)
