"""`python -m services.gateway.openapi_export [OUT]`: the gateway's OpenAPI schema as JSON (stdout
or OUT), with the default limits whatever the environment says, so the committed copy
(clients/web/openapi.json, the source of the browser's generated types) is reproducible."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from services.common.settings import GatewaySettings, Limits
from services.gateway.app import create_app


def openapi_schema() -> dict:
    settings = GatewaySettings(env="development", api_keys=None, limits=Limits.model_construct())
    return create_app(settings).openapi()


def main(argv: list[str]) -> int:
    text = json.dumps(openapi_schema(), indent=1, sort_keys=True, ensure_ascii=False) + "\n"
    if argv:
        Path(argv[0]).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
