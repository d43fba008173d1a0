"""ASGI middleware that runs before any route: security headers on every response, and the API
key checked (with failed attempts throttled per client address) before a body byte is read.

FastAPI parses a request's form body before it resolves the dependencies that check the key, so
without `AuthFirst` an anonymous client could make the gateway read and spool a 180 MB upload
only to be told 401 at the end. `AuthFirst` answers body-carrying requests (POST, PUT, PATCH)
under /v1 from the headers alone; `get_tenant` (deps.py) still checks every request, and both
count failures in the same `AuthThrottle`.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

# Own origin only. blob: is needed for images and the webcam recording the page makes itself
# (three.js' GLTFLoader fetches a GLB's textures from object URLs: without blob: in connect-src
# the live caricature showed untextured). The page's protobuf code is generated ahead of time
# (@bufbuild/protoc-gen-es), so no script needs eval; 'wasm-unsafe-eval' lets it compile
# WebAssembly only (meshoptimizer, which simplifies the live view's head: clients/web/src/livemesh.ts).
SCRIPT_SRC = "script-src 'self' 'wasm-unsafe-eval'"
CSP = (f"default-src 'self'; {SCRIPT_SRC}; img-src 'self' blob:; "
       "media-src 'self' blob:; connect-src 'self' blob:; "
       "worker-src 'self' blob:; object-src 'none'; base-uri 'none'; form-action 'self'; "
       "frame-ancestors 'none'")
# FastAPI's /docs and /redoc pages bootstrap with an inline script and style: allowed there
# (still nothing from another origin), nowhere else.
DOCS_CSP = CSP.replace(SCRIPT_SRC, "script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'")
DOCS_PATHS = ("/docs", "/redoc")
HEADERS = [(b"x-content-type-options", b"nosniff"), (b"x-frame-options", b"DENY"),
           (b"referrer-policy", b"no-referrer"), (b"cross-origin-opener-policy", b"same-origin")]
BODY_METHODS = ("POST", "PUT", "PATCH")


class SecurityHeaders:
    """Adds nosniff, a CSP of the page's own origin, frame-ancestors none and a referrer policy
    to every HTTP response, and drops any `server` header."""

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        csp = DOCS_CSP if scope["path"].startswith(DOCS_PATHS) else CSP

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = [(k, v) for k, v in message.get("headers", []) if k.lower() != b"server"]
                headers += [*HEADERS, (b"content-security-policy", csp.encode())]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, send_with_headers)


@dataclass
class AuthThrottle:
    """At most `limit` failed key checks per `window_s` per client address; past that every key
    check from the address (a right key too, or guessing would still pay) answers 429 until the
    window ends. In memory: per gateway instance, bounded to `max_addresses` entries."""

    limit: int = 20
    window_s: float = 60.0
    max_addresses: int = 10_000
    _failures: dict[str, tuple[float, int]] = field(default_factory=dict)

    def retry_after(self, address: str, now: float | None = None) -> int:
        """Seconds until `address` may try again; 0 when it may now."""
        if self.limit <= 0:
            return 0
        now = time.monotonic() if now is None else now
        start, count = self._failures.get(address, (now, 0))
        if now - start >= self.window_s:
            self._failures.pop(address, None)
            return 0
        return max(1, int(start + self.window_s - now + 0.999)) if count >= self.limit else 0

    def failed(self, address: str, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        start, count = self._failures.get(address, (now, 0))
        if now - start >= self.window_s:
            start, count = now, 0
        if len(self._failures) >= self.max_addresses and address not in self._failures:
            self._prune(now)
        self._failures[address] = (start, count + 1)

    def _prune(self, now: float) -> None:
        for address, (start, _) in list(self._failures.items()):
            if now - start >= self.window_s:
                del self._failures[address]
        while len(self._failures) >= self.max_addresses:  # all fresh: forget the oldest
            del self._failures[next(iter(self._failures))]


def client_address(scope) -> str:
    client = scope.get("client")
    return client[0] if client else "unknown"


def key_refusal(keys, throttle: AuthThrottle, address: str, presented: str | None
                ) -> tuple[int, str, dict[str, str]] | None:
    """None when `presented` is a known key; else (status, detail, headers) of the refusal."""
    wait = throttle.retry_after(address)
    if wait:
        return 429, (f"too many failed API-key checks from {address}; retry in {wait} s"), \
            {"Retry-After": str(wait)}
    if presented and keys.tenant_for(presented) is not None:
        return None
    throttle.failed(address)
    detail = ("unknown API key: check the X-API-Key header" if presented else
              "missing API key: send it in the X-API-Key header")
    return 401, detail, {}


class AuthFirst:
    """Refuses a body-carrying /v1 request without a valid X-API-Key before reading its body."""

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] not in BODY_METHODS \
                or not scope["path"].startswith("/v1/"):
            return await self.app(scope, receive, send)
        state = scope["app"].state
        presented = next((v.decode("latin-1") for k, v in scope["headers"] if k == b"x-api-key"), None)
        refusal = key_refusal(state.services.keys, state.auth_throttle, client_address(scope), presented)
        if refusal is None:
            return await self.app(scope, receive, send)
        status, detail, headers = refusal
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"connection", b"close"),
                                *((k.lower().encode(), v.encode()) for k, v in headers.items())]})
        await send({"type": "http.response.body", "body": json.dumps({"detail": detail}).encode()})
