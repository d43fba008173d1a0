"""Every log a test run wrote, searched for every secret the run used (API keys, the embedded
Redis passwords, the development keys made per data folder): tests/conftest.py runs it when the
session ends and fails the run on a hit."""

from __future__ import annotations

from pathlib import Path

SECRET_FILES = ("dev-api-key", "redis.password")
# The launcher's console banner shows the development key on purpose (it is how a user signs in:
# `make run` prints it); the e2e tests keep that console in launcher.log, so those lines are skipped.
BANNER_LINES = ("  open (signed in): ", "  development API key: ")


def known_secrets(root: Path) -> set[str]:
    """The fixed test keys and every secret file made under `root`."""
    from tests.integration.conftest import API_KEYS
    from tests.unit.services.conftest import KEYS

    found = {*API_KEYS.values(), *KEYS.values()}
    for name in SECRET_FILES:
        for path in root.rglob(name):
            value = path.read_text(errors="replace").strip()
            if value:
                found.add(value)
    return found


def secrets_in_logs(root: Path, secrets: set[str] | None = None) -> list[tuple[str, str]]:
    """[(log file, the first 6 characters of the secret found in it)] for every *.log under root."""
    secrets = known_secrets(root) if secrets is None else secrets
    hits = []
    for log in root.rglob("*.log"):
        text = "\n".join(line for line in log.read_text(errors="replace").splitlines()
                         if not line.startswith(BANNER_LINES))
        hits += [(str(log), s[:6]) for s in secrets if s in text]
    return hits
