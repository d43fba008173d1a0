"""Session ownership by one service instance at a time, through an expiring lease key.

An instance claims a session with SET NX PX (atomic: exactly one wins), renews every
`renew_s` with a compare-and-extend script, and gives it up with compare-and-delete. If the
instance dies its lease expires after `lease_s` and another instance's scan claims the session;
the first frame after that comes from the new owner, so a session moves within
lease_s + scan_s + stagger (at most max_stagger_s) + (time to load the avatar), about 2 s
with the defaults.
"""

from __future__ import annotations

from dataclasses import dataclass

import redis

from services.platform import bus

# KEYS[1] lease, ARGV[1] owner, ARGV[2] ms: extend only our own lease; 0 if it is not ours.
_RENEW = """
if redis.call('GET', KEYS[1]) == ARGV[1] then
  return redis.call('PEXPIRE', KEYS[1], ARGV[2])
end
return 0
"""
# KEYS[1] lease, ARGV[1] owner: delete only our own lease.
_RELEASE = """
if redis.call('GET', KEYS[1]) == ARGV[1] then
  return redis.call('DEL', KEYS[1])
end
return 0
"""


@dataclass(frozen=True)
class LeaseTiming:
    # 1.0 s leases renewed every 0.4 s were lost by a live owner at load 12 (its main thread
    # starved while three sessions loaded models); at 1.5 s the takeover gap was 2.1-2.3 s at
    # load 12 (issue 19 asks p95 <= 2 s). Renewing every 0.2 s leaves a 1.0 s lease 0.8 s of
    # stall before it is lost, twice the old margin's share.
    lease_s: float = 1.0   # how long a lease lives without renewal
    renew_s: float = 0.2   # how often the owner renews
    scan_s: float = 0.1    # how often an instance looks for unowned sessions
    # An instance owning k sessions waits k * stagger_s before claiming an unowned one, so
    # the least loaded instance usually wins and sessions spread over instances.
    stagger_s: float = 0.15
    max_stagger_s: float = 0.6  # so a busy survivor still takes a dead instance's sessions in time


class Leases:
    """Claim, renew and release sessions' leases for one instance (`owner`) and role."""

    def __init__(self, r: redis.Redis, owner: str, role: str = "tracking",
                 timing: LeaseTiming | None = None) -> None:
        self.r = r
        self.owner = owner
        self.role = role
        self.timing = timing or LeaseTiming()
        self._renew = r.register_script(_RENEW)
        self._release = r.register_script(_RELEASE)

    def _ms(self) -> int:
        return int(self.timing.lease_s * 1000)

    def claim(self, sid: str) -> bool:
        """Take the session if nobody holds it; True when this instance now owns it."""
        return bool(self.r.set(bus.lease_key(sid, self.role), self.owner, nx=True, px=self._ms()))

    def renew(self, sids: list[str]) -> dict[str, bool]:
        """Extend our leases; {sid: still ours}. A session whose hash is gone counts as lost."""
        if not sids:
            return {}
        pipe = self.r.pipeline(transaction=False)
        for sid in sids:
            self._renew(keys=[bus.lease_key(sid, self.role)], args=[self.owner, self._ms()], client=pipe)
            pipe.exists(bus.session_key(sid))
        replies = pipe.execute()
        return {sid: bool(replies[2 * i]) and bool(replies[2 * i + 1]) for i, sid in enumerate(sids)}

    def release(self, sid: str) -> None:
        self._release(keys=[bus.lease_key(sid, self.role)], args=[self.owner])

    def unowned(self, sids: list[str] | None = None) -> list[str]:
        """Live sessions (all, or those given) with no lease of this role."""
        if sids is None:
            sids = sorted(_s(x) for x in self.r.smembers(bus.SESSIONS))
        if not sids:
            return []
        held = self.r.mget([bus.lease_key(sid, self.role) for sid in sids])
        return [sid for sid, owner in zip(sids, held, strict=True) if owner is None]

    def holder(self, sid: str) -> str | None:
        value = self.r.get(bus.lease_key(sid, self.role))
        return None if value is None else _s(value)


def _s(value: bytes | str) -> str:
    return value.decode() if isinstance(value, bytes) else value
