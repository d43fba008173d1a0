"""A real embedded redis-server per test module (fast: it starts in well under a second)."""

from __future__ import annotations

import pytest

from magicmirror.infra.connection import connect
from magicmirror.infra.redis_server import EmbeddedRedis


@pytest.fixture(scope="module")
def redis_server(tmp_path_factory):
    server = EmbeddedRedis(tmp_path_factory.mktemp("redis")).start()
    yield server
    server.stop()


@pytest.fixture
def r(redis_server):
    client = connect(redis_server.url)
    client.flushall()
    yield client
    client.close()
