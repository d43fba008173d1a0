"""docker-compose.yml runs the same processes as `make run` (services/launcher.py), with the
ports and variables the settings classes read. No Docker engine runs here, so it is parsed."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from magicmirror.settings import Settings
from services.common.settings import CommonSettings, GatewaySettings, WorkerSettings
from services.launcher import LIVE_SERVICES

REPO = Path(__file__).resolve().parents[3]
COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
REDIS = ("redis", "redis-live")


def _env_names(settings_cls) -> set[str]:
    prefix = settings_cls.model_config.get("env_prefix", "")
    names = set()
    for name, field in settings_cls.model_fields.items():
        alias = field.validation_alias
        names.add(alias if isinstance(alias, str) else f"{prefix}{name}".upper())
    return names


def test_compose_runs_every_service_the_launcher_runs():
    commands = {name: svc.get("command") for name, svc in COMPOSE["services"].items() if name not in REDIS}
    modules = {cmd[-1] for cmd in commands.values()}
    assert modules == {"services.gateway", "services.worker", *LIVE_SERVICES}
    for cmd in commands.values():
        assert cmd[:2] == ["python", "-m"]
    assert "services.launcher" in (REPO / "Makefile").read_text()


def test_compose_variables_are_settings_the_services_read():
    known = (_env_names(GatewaySettings) | _env_names(WorkerSettings) | _env_names(CommonSettings)
             | _env_names(Settings) | {"MM_API_KEYS"})
    for name, svc in COMPOSE["services"].items():
        if name in REDIS:
            continue
        for var in svc["environment"]:
            assert var in known, f"{name} sets {var}, which no settings class reads"
        assert svc["environment"]["REDIS_URL"].startswith("redis://redis:")
        assert svc["environment"]["LIVE_REDIS_URL"].startswith("redis://redis-live:")


def test_gateway_port_matches_settings_and_is_published():
    gateway = COMPOSE["services"]["gateway"]
    port = int(gateway["environment"]["MM_PORT"])
    assert port == GatewaySettings.model_fields["port"].default
    assert f"{port}:{port}" in gateway["ports"]
    assert gateway["environment"]["MM_HOST"] == "0.0.0.0"


def test_redis_persists_and_the_live_bus_does_not():
    cmd = " ".join(COMPOSE["services"]["redis"]["command"])
    assert re.search(r"--appendonly\s+yes", cmd)
    live = COMPOSE["services"]["redis-live"]["command"]
    assert live[live.index("--appendonly") + 1] == "no" and live[live.index("--save") + 1] == ""
