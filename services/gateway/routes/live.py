"""WS /v1/avatars/{avatar_id}/live: a live session (protobuf messages of proto/magicmirror/v1/live.proto).

The API key comes in the X-API-Key header or, since browsers cannot set WebSocket headers, as a
one-time ticket (`?ticket=`, from POST /v1/live/tickets with the key in its header; valid for
TICKET_TTL_S and spent on first use), so that no key is ever in a URL, where uvicorn and proxies
log it. Refusals (no/unknown key, unknown or another tenant's avatar, an avatar
still building or failed, too many sessions) are sent as one fatal Error message, then the socket
closes with a 4xxx code mirroring HTTP (4401, 4404, 4409, 4429). The per-session work is services.gateway.bridge.
"""

from __future__ import annotations

import time
import uuid
from pathlib import Path

import redis.asyncio as aioredis
from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect
from fastapi.responses import PlainTextResponse

from magicmirror.live.wire import error_message
from magicmirror.proto_gen import live_pb2 as pb
from services.gateway.bridge import Bridge
from services.gateway.deps import ServicesDep, TenantDep
from services.gateway.schemas import LiveTicket
from services.gateway.security import client_address, key_refusal
from services.platform import bus, keys
from services.platform.avatars import AvatarState
from services.platform.layout import avatar_file

router = APIRouter(tags=["live"])


async def _refuse(ws: WebSocket, code: int, close_code: int, text: str) -> None:
    await ws.send_bytes(error_message(code, text, fatal=True))
    await ws.close(code=close_code, reason=text[:120])


PROTO_FILE = Path(__file__).resolve().parents[3] / "proto/magicmirror/v1/live.proto"


@router.get("/v1/live/proto", response_class=PlainTextResponse,
            summary="The live WebSocket's message schema (protobuf)",
            description=(
                "WebSocket `/v1/avatars/{avatar_id}/live?ticket=TICKET[&vertices=f16|f32]` (the "
                "ticket from `POST /v1/live/tickets`, or the key in an `X-API-Key` header; OpenAPI "
                "cannot describe WebSockets, so it is documented here). Each binary message the "
                "client sends is a `ClientMessage` (a `LiveFrame`: JPEG/WebP bytes, width, height, "
                "seq, capture time; or a `LiveControl`: mode, strength); each message it receives is "
                "a `ServerMessage`: `SessionStart` (blendshape names, vertex count, limits), then one "
                "`LiveResult` per processed frame (seq, pose, weights, vertices, timings, dropped "
                "count), `Error` (with a code and what to fix; fatal ones end the session) and "
                "`SessionEnd`. Refusals close with 4401 (key), 4404 (avatar), 4409 (avatar not "
                "ready), 4429 (too many sessions). This endpoint returns the .proto file itself."))
def live_proto() -> str:
    return PROTO_FILE.read_text()


TICKET_TTL_S = 30


@router.post("/v1/live/tickets", response_model=LiveTicket, responses={401: {}, 429: {}},
             summary="A one-time ticket that opens one live WebSocket (browsers cannot send headers)")
def create_live_ticket(services: ServicesDep, tenant: TenantDep) -> LiveTicket:
    ticket = uuid.uuid4().hex
    services.redis.set(keys.live_ticket_key(ticket), tenant, ex=TICKET_TTL_S)
    return LiveTicket(ticket=ticket, expires_in_s=TICKET_TTL_S)


async def _spend_ticket(services, ticket: str) -> str | None:
    """The ticket's tenant, deleting it (one use); None for an unknown, spent or expired one."""
    if not keys.is_id(ticket):
        return None
    pipe = services.aredis.pipeline(transaction=True)  # GET + DEL in one MULTI: one use only
    pipe.get(keys.live_ticket_key(ticket))
    pipe.delete(keys.live_ticket_key(ticket))
    tenant, _ = await pipe.execute()
    return tenant


async def _session_tenant(websocket: WebSocket, ticket: str | None) -> tuple[str | None, str]:
    """(tenant, why not) from the X-API-Key header or the ticket; failures are throttled per
    client address like the HTTP routes' (see services.gateway.security)."""
    state = websocket.app.state
    api_key = websocket.headers.get("x-api-key")
    address = client_address(websocket.scope)
    if api_key or not ticket:
        refusal = key_refusal(state.services.keys, state.auth_throttle, address, api_key)
        if refusal is not None:
            return None, refusal[1].replace("X-API-Key header", "X-API-Key header or ?ticket=")
        return state.services.keys.tenant_for(api_key), ""
    wait = state.auth_throttle.retry_after(address)
    if wait:
        return None, f"too many failed attempts from {address}; retry in {wait} s"
    tenant = await _spend_ticket(state.services, ticket)
    if tenant is None:
        state.auth_throttle.failed(address)
        return None, "unknown, used or expired ticket: get a new one from POST /v1/live/tickets"
    return tenant, ""


@router.websocket("/v1/avatars/{avatar_id}/live")
async def live_session(websocket: WebSocket, avatar_id: str,
                       ticket: str | None = Query(None, description="one-time ticket (browsers)"),
                       vertices: str = Query("f16", pattern="^(f16|f32)$",
                                             description="vertex encoding of results")) -> None:
    services = websocket.app.state.services
    settings = services.settings.live
    await websocket.accept()
    tenant, why = await _session_tenant(websocket, ticket)
    if tenant is None:
        return await _refuse(websocket, pb.Error.BAD_MESSAGE, 4401, why)
    avatar = services.avatars.get(avatar_id, tenant)
    if avatar is None:
        return await _refuse(websocket, pb.Error.BAD_MESSAGE, 4404, f"no avatar {avatar_id}")
    if avatar.state != AvatarState.ready:
        why = (f"avatar {avatar_id} is still building (job {avatar.job_id}); start the live "
               "session when the job is done" if avatar.state == AvatarState.building else
               f"avatar {avatar_id} failed to build ({avatar.error}); build it again")
        return await _refuse(websocket, pb.Error.AVATAR_NOT_READY, 4409, why)
    path = services.storage.local_path(avatar_file(avatar_id, "blendshapes.npz"))
    if path is None or not path.is_file():
        return await _refuse(websocket, pb.Error.AVATAR_NOT_READY, 4409,
                             f"avatar {avatar_id} has no blendshapes.npz; build it again")
    info = bus.SessionInfo(
        session_id=uuid.uuid4().hex, avatar_id=avatar_id, tenant=tenant, blendshapes=str(path),
        vertex_encoding=pb.VERTEX_FLOAT16 if vertices == "f16" else pb.VERTEX_FLOAT32,
        translation=settings.translation, created_ms=int(time.time() * 1000))
    r = aioredis.from_url(services.settings.require_live_redis_url(), socket_connect_timeout=2.0)
    bridge = Bridge(r, info, settings.wire_limits(), websocket.send_bytes, _receiver(websocket),
                    no_owner_s=settings.no_owner_s)
    try:
        if not await bridge.admit(settings.max_sessions_per_tenant):
            return await _refuse(websocket, pb.Error.TOO_MANY_SESSIONS, 4429,
                                 f"this key's tenant already has {settings.max_sessions_per_tenant} "
                                 "live sessions open; close one first")
        reason = await bridge.run()
    finally:
        await r.aclose()
    if reason != "client closed the connection":
        try:
            await websocket.close(code=1000, reason=reason[:120])
        except RuntimeError:
            pass  # already closed


def _receiver(ws: WebSocket):
    async def receive() -> bytes | str | None:
        try:
            message = await ws.receive()
        except WebSocketDisconnect:
            return None
        if message["type"] == "websocket.disconnect":
            return None
        return message.get("bytes") if message.get("bytes") is not None else message.get("text", "")
    return receive
