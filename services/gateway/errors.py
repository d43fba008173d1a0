"""Every error the API returns, and how each maps to HTTP, in one place.

Bodies are {"detail": "<what is wrong and what to do>"}; nothing internal leaks to the client.
"""

from __future__ import annotations

import logging

import redis
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from magicmirror.errors import InputError
from services.platform.storage import StorageError

log = logging.getLogger(__name__)


class ApiError(Exception):
    status = 400

    def __init__(self, detail: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.detail, self.headers = detail, headers


class Unauthorized(ApiError):
    status = 401


class NotFound(ApiError):
    status = 404


class Conflict(ApiError):
    status = 409


class TooLarge(ApiError):
    status = 413


class Unprocessable(ApiError):
    status = 422


class RateLimited(ApiError):
    status = 429


def _body(status: int, detail: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"detail": detail}, status_code=status, headers=headers)


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ApiError)
    async def api_error(_: Request, exc: ApiError) -> JSONResponse:
        return _body(exc.status, exc.detail, exc.headers)

    @app.exception_handler(InputError)
    async def input_error(_: Request, exc: InputError) -> JSONResponse:
        return _body(422, str(exc))

    @app.exception_handler(RequestValidationError)
    async def validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        parts = []
        for err in exc.errors():
            where = ".".join(str(p) for p in err.get("loc", ()) if p not in ("body", "query", "path"))
            parts.append(f"{where}: {err.get('msg')}" if where else str(err.get("msg")))
        return _body(422, "; ".join(parts) or "invalid request")

    @app.exception_handler(StorageError)
    async def storage_error(_: Request, exc: StorageError) -> JSONResponse:
        log.error("storage error: %s", exc)
        return _body(507, f"the server cannot store data right now ({exc}); try again later")

    for error in (redis.ConnectionError, redis.TimeoutError, redis.BusyLoadingError):
        @app.exception_handler(error)
        async def unavailable(_: Request, exc: Exception) -> JSONResponse:
            log.error("Redis unavailable: %s", exc)
            return _body(503, "the job store is unavailable; try again in a few seconds",
                         {"Retry-After": "2"})
