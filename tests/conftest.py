"""Shared fixtures: the ../shared test data (skipped with a reason when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
FACES = SHARED / "fixtures" / "faces"


@pytest.fixture(scope="session")
def faces_dir() -> Path:
    if not FACES.is_dir():
        pytest.skip(f"test fixtures not found at {FACES} (../shared is absent)")
    return FACES


@pytest.fixture(scope="session")
def astronaut():
    """(512, 512, 3) uint8 RGB public-domain face photo from scikit-image."""
    from skimage import data

    return data.astronaut()


def pytest_sessionfinish(session, exitstatus):
    """No secret in any log: grep every log this run wrote for every key and password it used."""
    from tests.log_secrets import secrets_in_logs

    factory = getattr(session.config, "_tmp_path_factory", None)
    if factory is None:
        return
    try:
        base = factory.getbasetemp()
    except (OSError, ValueError):
        return
    hits = secrets_in_logs(Path(base))
    if hits:
        print("\nsecrets found in logs (file, secret prefix):", *hits, sep="\n  ")
        session.exitstatus = 1
