"""The process loop both live services share: connect to the live bus's Redis (LIVE_REDIS_URL,
else REDIS_URL), run a runtime.Instance for one Role until SIGTERM/SIGINT."""

from __future__ import annotations

import signal

from services.common.settings import LiveServiceSettings
from services.platform.connection import connect, wait_for_redis
from services.platform.ownership import LeaseTiming
from services.platform.runtime import Instance, Role


def serve(role: Role, settings: LiveServiceSettings) -> int:
    url = settings.require_live_redis_url()
    wait_for_redis(url)
    r = connect(url, decode_responses=False)  # payloads are protobuf bytes
    instance = Instance(r, role, settings.max_sessions, LeaseTiming(lease_s=settings.lease_s),
                        settings.heartbeat_file)
    signal.signal(signal.SIGTERM, lambda *_: instance.stop())
    signal.signal(signal.SIGINT, lambda *_: instance.stop())
    instance.run()
    return 0
