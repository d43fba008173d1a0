"""Every Redis key name, built in one place from validated ids (so an id can never reach into
another record's key space: `<id>:jobs` or `a/b` is not an id and raises InvalidId).

  mm:job:<job>                 hash: a job;  mm:job:<job>:events  stream: its changes
  mm:queue:<name>[:dead]       stream: the job queue (and its dead letters)
  mm:avatar:<avatar>           hash: an avatar;  mm:avatar:<avatar>:jobs  set: its job ids
  mm:tenant:<tenant>:avatars   sorted set: a tenant's avatars
  mm:rate:<hash>:<window>      counter: requests of one key in one window
  mm:live:...                  live sessions (see services.platform.bus for what each holds)
"""

from __future__ import annotations

import re

KEY_PREFIX = "mm"
LIVE_PREFIX = f"{KEY_PREFIX}:live"
LIVE_SESSIONS = f"{LIVE_PREFIX}:sessions"
LIVE_STREAMS = ("in", "tracked", "out")

_ID = re.compile(r"[0-9a-f]{32}")          # uuid4().hex: avatars, jobs, live sessions, tickets
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,64}")  # tenants, queue names (from configuration)


class InvalidId(ValueError):
    """A string that is not of an id's (or a name's) format."""


def is_id(value: object) -> bool:
    """Whether `value` is a 32-character lower-case hex id."""
    return isinstance(value, str) and _ID.fullmatch(value) is not None


def check_id(value: str, what: str = "id") -> str:
    if not is_id(value):
        raise InvalidId(f"{what} {str(value)[:40]!r} is not a 32-character hex id")
    return value


def check_name(value: str, what: str = "name") -> str:
    if not isinstance(value, str) or _NAME.fullmatch(value) is None:
        raise InvalidId(f"{what} {str(value)[:40]!r} is not 1-64 characters of A-Z a-z 0-9 _ . -")
    return value


def job_key(job_id: str) -> str:
    return f"{KEY_PREFIX}:job:{check_id(job_id, 'job id')}"


def events_key(job_id: str) -> str:
    return f"{job_key(job_id)}:events"


def queue_key(name: str) -> str:
    return f"{KEY_PREFIX}:queue:{check_name(name, 'queue name')}"


def avatar_key(avatar_id: str) -> str:
    return f"{KEY_PREFIX}:avatar:{check_id(avatar_id, 'avatar id')}"


def avatar_jobs_key(avatar_id: str) -> str:
    return f"{avatar_key(avatar_id)}:jobs"


def tenant_avatars_key(tenant: str) -> str:
    return f"{KEY_PREFIX}:tenant:{check_name(tenant, 'tenant')}:avatars"


def rate_key(key_digest: str, window: int) -> str:
    return f"{KEY_PREFIX}:rate:{check_name(key_digest, 'key digest')}:{int(window)}"


def live_session_key(sid: str) -> str:
    return f"{LIVE_PREFIX}:session:{check_id(sid, 'session id')}"


def live_tenant_sessions_key(tenant: str) -> str:
    return f"{LIVE_PREFIX}:tenant:{check_name(tenant, 'tenant')}:sessions"


def live_lease_key(sid: str, role: str = "tracking") -> str:
    return f"{LIVE_PREFIX}:{'lease' if role == 'tracking' else 'tlease'}:{check_id(sid, 'session id')}"


def live_stream_key(sid: str, name: str) -> str:
    if name not in LIVE_STREAMS:
        raise InvalidId(f"live stream {name!r} is not one of {LIVE_STREAMS}")
    return f"{LIVE_PREFIX}:{check_id(sid, 'session id')}:{name}"


def live_ticket_key(ticket: str) -> str:
    return f"{LIVE_PREFIX}:ticket:{check_id(ticket, 'ticket')}"


def live_session_keys(sid: str) -> list[str]:
    """Every key one live session writes (what deleting it removes)."""
    return [live_session_key(sid), live_lease_key(sid), live_lease_key(sid, "translation"),
            *(live_stream_key(sid, n) for n in LIVE_STREAMS)]
