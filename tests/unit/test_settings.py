"""The settings tree and its one table (docs/settings.md) list the same variables."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from magicmirror.settings import Settings
from services.common.settings import (
    CommonSettings,
    GatewaySettings,
    LauncherSettings,
    LiveServiceSettings,
    WorkerSettings,
    env_names,
)

DOC = Path(__file__).resolve().parents[2] / "docs" / "settings.md"
ROW = re.compile(r"^\| `([A-Z_]+)` \|", re.M)
TREE = (Settings, CommonSettings, GatewaySettings, LauncherSettings, WorkerSettings, LiveServiceSettings)


def read_by_the_tree() -> dict[str, tuple[type, str]]:
    names: dict[str, tuple[type, str]] = {}
    for cls in TREE:
        names.update(env_names(cls))
    return names


def test_every_documented_variable_is_read_and_every_field_is_documented():
    documented = ROW.findall(DOC.read_text())
    assert len(documented) == len(set(documented)), "a variable is listed twice"
    read = read_by_the_tree()
    assert set(documented) - set(read) == set(), "documented, but no settings class reads it"
    assert set(read) - set(documented) == set(), "a settings field missing from docs/settings.md"


@pytest.mark.parametrize("env", ["MM_LIMIT_MAX_PHOTO_PIXELS", "MM_LIVE_MAX_WIDTH", "MM_WORKERS", "MM_THREADS"])
def test_a_variable_sets_its_field(monkeypatch, env):
    cls, field = read_by_the_tree()[env]
    monkeypatch.setenv(env, "7")
    assert getattr(cls(), field) == 7, f"{env} does not set {cls.__name__}.{field}"


def test_the_library_and_the_services_share_the_library_fields():
    """One field per idea: the services read the photo pixel limit and the folders through the
    library's Settings, not copies of them."""
    for cls in (CommonSettings, GatewaySettings, WorkerSettings, LiveServiceSettings):
        assert issubclass(cls, Settings)
    assert env_names(GatewaySettings)["MM_LIMIT_MAX_PHOTO_PIXELS"][1] == "max_photo_pixels"
