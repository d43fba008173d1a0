"""Unit-test fixtures shared across areas: a real embedded redis-server per test module (it
starts in well under a second)."""

from __future__ import annotations

import pytest

from services.platform.redis_server import EmbeddedRedis


@pytest.fixture(scope="module")
def redis_server(tmp_path_factory):
    server = EmbeddedRedis(tmp_path_factory.mktemp("redis")).start()
    yield server
    server.stop()
