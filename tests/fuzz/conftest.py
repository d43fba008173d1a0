"""Fuzz tests: hostile bytes into every decoder and hostile requests into the gateway.

The in-process gateway (TestClient on a real embedded Redis, two tenants) is the one
tests/unit/services uses, imported here so both exercise the same app.
"""

from __future__ import annotations

import resource

import pytest

from tests.unit.conftest import redis_server  # noqa: F401 - fixture
from tests.unit.services.conftest import client, make_client  # noqa: F401 - fixtures


def peak_rss_mb() -> float:
    """This process's peak resident memory so far, in MB (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


@pytest.fixture
def bounded_memory():
    """Fails the test if this process's peak memory grew by more than 300 MB during it: a
    decoder that believed a forged header would allocate gigabytes."""
    before = peak_rss_mb()
    yield
    grown = peak_rss_mb() - before
    assert grown < 300, f"peak memory grew by {grown:.0f} MB"


def pytest_collection_modifyitems(items):
    """A hung decoder or request fails its test after 3 minutes instead of stalling the run
    (each decoder example also has a hypothesis deadline)."""
    for item in items:
        if "tests/fuzz" in str(item.fspath) and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(180))
