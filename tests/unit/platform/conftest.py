"""A flushed client of the module's embedded redis-server (tests/unit/conftest.py)."""

from __future__ import annotations

import pytest

from services.platform.connection import connect


@pytest.fixture
def r(redis_server):
    client = connect(redis_server.url)
    client.flushall()
    yield client
    client.close()
