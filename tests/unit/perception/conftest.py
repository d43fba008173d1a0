"""One landmarker per test session (model loading is the slow part)."""

from __future__ import annotations

import pytest

from magicmirror.settings import get_settings


@pytest.fixture(scope="session")
def landmarker():
    from magicmirror.errors import ModelFilesMissing
    from magicmirror.perception import create_landmarker

    try:
        return create_landmarker(get_settings().model_dir, threads=1)
    except ModelFilesMissing as exc:
        pytest.skip(str(exc))
