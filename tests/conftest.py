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
