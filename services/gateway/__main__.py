"""`python -m services.gateway`: serve the app with uvicorn on MM_HOST:MM_PORT."""

import sys

import uvicorn

from services.common.logging import configure_logging
from services.common.settings import gateway_settings
from services.gateway.app import create_app


def main() -> int:
    try:
        settings = gateway_settings()
        settings.require_redis_url()
    except (ValueError, RuntimeError) as exc:  # unsafe keys in production, no REDIS_URL
        print(f"error: {exc}", file=sys.stderr)
        return 2
    configure_logging("gateway", settings.log_level, secrets=tuple(settings.key_map()))
    # Live frames are JPEG/WebP: deflating them saves nothing and costs ~0.8 ms of CPU each.
    # A client that vanished without a FIN or RST misses two pings: its session ends within
    # ws_ping_interval + ws_ping_timeout (4 s), so its slot is free within the 5 s promised.
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port,
                log_level=settings.log_level.lower(), access_log=False, log_config=None,
                ws_per_message_deflate=False, server_header=False,
                ws_ping_interval=2.0, ws_ping_timeout=2.0)
    return 0


raise SystemExit(main())
