"""Reading uploads under limits, before anything is stored: sizes per file and per request.

`BodyLimit` is ASGI middleware that refuses a request whose body (declared or actually sent,
chunked included) exceeds the limit for its route, so an oversized upload is never spooled whole.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

from fastapi import UploadFile

from services.gateway.errors import TooLarge

CHUNK = 1 << 20


def read_upload(upload: UploadFile, max_bytes: int, name: str) -> bytes:
    """The upload's bytes; TooLarge naming `name` when it exceeds max_bytes."""
    data = upload.file.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise TooLarge(f"{name}: larger than {max_bytes // 1_000_000} MB; send a smaller file")
    return data


def save_upload(upload: UploadFile, path: Path, max_bytes: int, name: str) -> int:
    """Copy the upload to `path` in chunks; TooLarge (and nothing left) past max_bytes."""
    total = 0
    try:
        with open(path, "wb") as out:
            while block := upload.file.read(CHUNK):
                total += len(block)
                if total > max_bytes:
                    raise TooLarge(f"{name}: larger than {max_bytes // 1_000_000} MB; send a smaller file")
                out.write(block)
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return total


def safe_suffix(filename: str | None, default: str) -> str:
    suffix = Path(filename or "").suffix.lower()
    return suffix if re.fullmatch(r"\.[a-z0-9]{1,5}", suffix) else default


class BodyLimit:
    """Refuse request bodies over `limit_for(path)` bytes with 413 (before the route parses them)."""

    def __init__(self, app, limit_for: Callable[[str], int]) -> None:
        self.app, self.limit_for = app, limit_for

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS", "DELETE"):
            return await self.app(scope, receive, send)
        limit = self.limit_for(scope["path"])
        declared = dict(scope["headers"]).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            return await self._refuse(send, limit)
        received = 0
        refused = False

        async def counting_receive():
            # Past the limit: answer 413 ourselves and tell the app the client went away, so
            # the rest of the body is never read (raising here would surface as a parse error).
            nonlocal received, refused
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    refused = True
                    await self._refuse(send, limit)
                    return {"type": "http.disconnect"}
            return message

        async def guarded_send(message):
            if not refused:
                await send(message)

        try:
            await self.app(scope, counting_receive, guarded_send)
        except Exception:
            if not refused:
                raise

    async def _refuse(self, send, limit: int) -> None:
        body = json.dumps({"detail": _too_large(limit)}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


def _too_large(limit: int) -> str:
    return f"request body larger than {limit / 1e6:.1f} MB for this endpoint; send fewer or smaller files"
