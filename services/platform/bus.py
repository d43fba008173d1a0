"""Redis keys and stream operations of live sessions (measured choice: Streams, see
docs/architecture-live.md).

Per session `sid`:
  mm:live:session:<sid>   hash: avatar_id, tenant, blendshapes (file path), vertex_encoding,
                          translation ("inline" | "service"), created_ms, ended (a reason, once
                          a service ended it), and the owner's checkpoint (last_index, dropped)
                          so a new owner continues the counts
  mm:live:lease:<sid>     string: tracking instance id, expires unless renewed (ownership)
  mm:live:tlease:<sid>    the same for the translation service (split mode only)
  mm:live:<sid>:in        stream gateway -> tracking: field "m" = BusInput bytes
  mm:live:<sid>:tracked   stream tracking -> translation (split mode): "m" = BusTracked bytes
  mm:live:<sid>:out       stream -> gateway: "m" = ServerMessage bytes, forwarded verbatim
  mm:live:sessions        set of live session ids (what services scan to find work)
  mm:live:tenant:<t>:sessions  set of a tenant's open session ids (the per-tenant cap)

Streams are capped (XADD MAXLEN ~), so a slow reader never makes Redis grow; the reader takes
everything waiting and keeps the newest frame (magicmirror.live.dropping).
"""

from __future__ import annotations

from dataclasses import dataclass

import redis

from services.platform import keys

PREFIX = keys.LIVE_PREFIX
SESSIONS = keys.LIVE_SESSIONS
STREAM_MAXLEN = 32     # entries kept per stream; ~1 s at 30 fps
SESSION_TTL_S = 3600   # a session's keys vanish an hour after the last write, even if orphaned
# A gateway keeps its sessions' hashes alive with this TTL, refreshed every watch (0.25 s): a
# session whose gateway died is gone within it, and its services let go at their next renewal.
SESSION_HEARTBEAT_TTL_S = 4
STREAM_TTL_S = 60      # every stream write renews it; a stream no one writes to is dropped
FIELD = b"m"


def session_key(sid: str) -> str:
    return keys.live_session_key(sid)


def tenant_sessions_key(tenant: str) -> str:
    return keys.live_tenant_sessions_key(tenant)


def lease_key(sid: str, role: str = "tracking") -> str:
    return keys.live_lease_key(sid, role)


def stream_key(sid: str, name: str) -> str:
    """name: 'in', 'tracked' or 'out'."""
    return keys.live_stream_key(sid, name)


@dataclass(frozen=True)
class SessionInfo:
    """What a service needs to run a session (the session hash, decoded)."""

    session_id: str
    avatar_id: str
    tenant: str
    blendshapes: str       # path of the avatar's blendshapes.npz on the shared storage
    vertex_encoding: int   # live_pb2.VertexEncoding
    translation: str       # "inline": tracking translates; "service": the translation service does
    created_ms: int
    ended: str = ""        # set (to the reason) by a service that ended the session

    def to_redis(self) -> dict[str, str]:
        return {"avatar_id": self.avatar_id, "tenant": self.tenant, "blendshapes": self.blendshapes,
                "vertex_encoding": str(self.vertex_encoding), "translation": self.translation,
                "created_ms": str(self.created_ms)}

    @classmethod
    def from_redis(cls, sid: str, fields: dict) -> SessionInfo | None:
        f = {_s(k): _s(v) for k, v in fields.items()}
        if "avatar_id" not in f:
            return None
        return cls(sid, f["avatar_id"], f.get("tenant", ""), f.get("blendshapes", ""),
                   int(f.get("vertex_encoding", 2)), f.get("translation", "inline"),
                   int(f.get("created_ms", 0)), f.get("ended", ""))


def _s(value: bytes | str) -> str:
    return value.decode() if isinstance(value, bytes) else value


def create_session(r: redis.Redis, info: SessionInfo) -> None:
    """Register a session for the services to pick up (gateway side)."""
    pipe = r.pipeline()
    pipe.hset(session_key(info.session_id), mapping=info.to_redis())
    pipe.expire(session_key(info.session_id), SESSION_TTL_S)
    pipe.sadd(SESSIONS, info.session_id)
    pipe.execute()


def delete_session(r: redis.Redis, sid: str) -> None:
    """Remove every key of a session; its owners notice on their next lease renewal and stop."""
    pipe = r.pipeline()
    pipe.srem(SESSIONS, sid)
    pipe.delete(*session_keys(sid))
    pipe.execute()


def session_keys(sid: str) -> list[str]:
    """Every key of one session (hash, leases, streams)."""
    return keys.live_session_keys(sid)


def load_session(r: redis.Redis, sid: str) -> SessionInfo | None:
    return SessionInfo.from_redis(sid, r.hgetall(session_key(sid)))


CHECKPOINT = ("last_index", "dropped", "mode", "strength", "shape_style")


def load_checkpoint(r: redis.Redis, sid: str) -> dict[str, float]:
    """What the previous owner left (pipeline.checkpoint()): {name: value} for those present."""
    values = r.hmget(session_key(sid), list(CHECKPOINT))
    return {k: float(v) for k, v in zip(CHECKPOINT, values, strict=True) if v is not None}


def xadd_capped(r: redis.Redis | redis.client.Pipeline, stream: str, payload: bytes) -> object:
    return r.xadd(stream, {FIELD: payload}, maxlen=STREAM_MAXLEN, approximate=True)


# KEYS[1] the session hash, KEYS[2..] streams; ARGV: maxlen, ttl s, n fields, n field/value
# pairs, then one payload per stream. Nothing is written once the session hash is gone (the
# gateway deleted the session): a late write would recreate its keys with no expiry, and the
# recreated hash would keep a dead session's lease renewed and its slot taken.
_PUBLISH = """
if redis.call('EXISTS', KEYS[1]) == 0 then return 0 end
local n = tonumber(ARGV[3])
for i = 2, #KEYS do
  redis.call('XADD', KEYS[i], 'MAXLEN', '~', ARGV[1], '*', 'm', ARGV[3 + 2 * n + i - 1])
  redis.call('EXPIRE', KEYS[i], ARGV[2])
end
if n > 0 then
  redis.call('HSET', KEYS[1], unpack(ARGV, 4, 3 + 2 * n))
end
return 1
"""


def publish(r: redis.Redis, sid: str, outputs: list[tuple[str, bytes]],
            fields: dict[str, str] | None = None) -> bool:
    """Append each (stream name, payload) and set `fields` on the session hash, atomically and
    only while the session exists; every stream written gets the session TTL. False: it is gone."""
    pairs = [str(x) for kv in (fields or {}).items() for x in kv]
    streams = [stream_key(sid, name) for name, _ in outputs]
    reply = r.eval(_PUBLISH, 1 + len(streams), session_key(sid), *streams, STREAM_MAXLEN,
                   STREAM_TTL_S, len(pairs) // 2, *pairs, *(payload for _, payload in outputs))
    return bool(reply)


def read_waiting(r: redis.Redis, stream: str, last_id: bytes | str, block_ms: int,
                 count: int = STREAM_MAXLEN) -> list[tuple[bytes, bytes]]:
    """Entries after last_id, waiting up to block_ms for the first: [(entry id, payload)]."""
    reply = r.xread({stream: last_id}, count=count, block=block_ms)
    if not reply:
        return []
    return [(eid, fields[FIELD]) for eid, fields in reply[0][1]]
