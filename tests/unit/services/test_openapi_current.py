"""clients/web/openapi.json (the source of the browser's generated types) is the gateway's schema:
regenerate with `make web-types` when this fails."""

from __future__ import annotations

import json
from pathlib import Path

from services.gateway.openapi_export import openapi_schema

COMMITTED = Path(__file__).resolve().parents[3] / "clients" / "web" / "openapi.json"


def test_committed_openapi_json_is_current():
    assert json.loads(COMMITTED.read_text(encoding="utf-8")) == openapi_schema(), \
        "clients/web/openapi.json is stale: run `make web-types`"
