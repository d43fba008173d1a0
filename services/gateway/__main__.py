"""`python -m services.gateway`: serve the app with uvicorn on MM_HOST:MM_PORT."""

import uvicorn

from services.common.logging import configure_logging
from services.common.settings import gateway_settings
from services.gateway.app import create_app


def main() -> int:
    settings = gateway_settings()
    configure_logging("gateway", settings.log_level)
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port,
                log_level=settings.log_level.lower(), access_log=False, log_config=None)
    return 0


raise SystemExit(main())
