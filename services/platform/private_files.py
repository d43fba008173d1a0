"""Files only this installation's owner may read: folders 0700, files 0600, and secrets (the
embedded Redis password, the development API key) made at random on first use and kept so."""

from __future__ import annotations

import os
import secrets
from pathlib import Path


def make_private(path: Path) -> None:
    """Folders 0700, files 0600 (faces are personal data: no other local user may read them)."""
    os.chmod(path, 0o700 if Path(path).is_dir() else 0o600)


def private_secret(path: Path, nbytes: int = 24) -> str:
    """The secret kept in `path`, made (random, url-safe, file 0600) the first time."""
    path = Path(path)
    if path.is_file():
        value = path.read_text().strip()
        if value:
            return value
    value = secrets.token_urlsafe(nbytes)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(value + "\n")
    os.chmod(path, 0o600)
    return value
