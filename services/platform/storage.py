"""Artifact storage behind one interface (`Storage`): a local folder (`LocalStorage`) is built in;
an S3-compatible backend would implement the same protocol (staging in a local folder, publishing
by uploading under a fresh version prefix and switching a pointer) and is not included.

Keys are slash-separated relative paths (avatars/<id>/regular.glb; the layout: services.platform.layout).
Writers never expose a
half-written artifact: a file is written to a temporary name and renamed into place, and a set of
files (an avatar folder) is built in a staging folder and renamed into place as a whole, so a
reader sees either the previous complete set or the new complete set. Staging folders are named
after the job and attempt that write them, so a retry removes what a crashed attempt left behind
while a stalled earlier attempt can never publish a later attempt's files.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import time
import uuid
from pathlib import Path
from typing import BinaryIO, Protocol

from services.platform.private_files import make_private

_KEY = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*(/[A-Za-z0-9][A-Za-z0-9._-]*)*$")
STAGING = ".staging"


class StorageError(OSError):
    """The store cannot hold or return an artifact (disk full, unwritable, missing)."""


def check_key(key: str) -> str:
    """A key made of safe path parts (no '..', no leading dot or slash); ValueError otherwise."""
    if not _KEY.match(key) or ".." in key.split("/"):
        raise ValueError(f"invalid storage key {key!r}")
    return key


class Storage(Protocol):
    def put_bytes(self, key: str, data: bytes) -> None: ...
    def get_bytes(self, key: str) -> bytes: ...
    def open(self, key: str) -> BinaryIO: ...
    def exists(self, key: str) -> bool: ...
    def size(self, key: str) -> int: ...
    def list(self, prefix: str) -> list[str]: ...
    def delete_prefix(self, prefix: str) -> None: ...
    def local_path(self, key: str) -> Path | None: ...
    def publish_folder(self, folder: Path, prefix: str) -> None: ...
    def staging_dir(self, owner: str, attempt: int = 0) -> Path: ...
    def discard_staging(self, owner: str, attempt: int | None = None) -> None: ...


class LocalStorage:
    """Artifacts as files under `root`; staging folders under `root/.staging` (same filesystem,
    so the final rename is atomic). Everything in it is private to its owner: the root and its
    folders 0700, every file published 0600, whatever the process's umask."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root).resolve()
        self.root.mkdir(parents=True, exist_ok=True, mode=0o700)
        (self.root / STAGING).mkdir(exist_ok=True, mode=0o700)
        make_private(self.root)
        make_private(self.root / STAGING)

    def _path(self, key: str) -> Path:
        return self.root / check_key(key)

    def put_bytes(self, key: str, data: bytes) -> None:
        path = self._path(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd, tmp = tempfile.mkstemp(dir=self.root / STAGING, prefix="put-")  # 0600
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(data)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, path)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
        except OSError as exc:
            raise StorageError(f"cannot write {key}: {exc.strerror or exc}") from exc

    def get_bytes(self, key: str) -> bytes:
        with self.open(key) as f:
            return f.read()

    def open(self, key: str) -> BinaryIO:
        try:
            return open(self._path(key), "rb")
        except FileNotFoundError as exc:
            raise KeyError(key) from exc

    def exists(self, key: str) -> bool:
        return self._path(key).is_file()

    def size(self, key: str) -> int:
        return self._path(key).stat().st_size

    def local_path(self, key: str) -> Path | None:
        path = self._path(key)
        return path if path.is_file() else None

    def list(self, prefix: str) -> list[str]:
        base = self._path(prefix.rstrip("/"))
        if not base.is_dir():
            return []
        return sorted(str(p.relative_to(self.root)) for p in base.rglob("*") if p.is_file())

    def delete_prefix(self, prefix: str) -> None:
        base = self._path(prefix.rstrip("/"))
        if base.is_dir():
            # Rename first so a concurrent reader never sees a partly deleted folder.
            doomed = self.root / STAGING / f"delete-{uuid.uuid4().hex}"
            os.replace(base, doomed)
            shutil.rmtree(doomed, ignore_errors=True)
        elif base.is_file():
            base.unlink()

    def staging_dir(self, owner: str, attempt: int = 0) -> Path:
        """A fresh empty staging folder for `owner` (a job id) and `attempt`. Folders of this and
        earlier attempts are removed first (what a crashed attempt left); a later attempt's, owned
        by a worker that took the job over, is left alone."""
        for path in self._staging_of(owner):
            if int(path.suffix[1:]) <= attempt:
                shutil.rmtree(path, ignore_errors=True)
        path = self.root / STAGING / f"{check_key(owner)}.{attempt}"
        try:
            path.mkdir(parents=True, mode=0o700)
        except OSError as exc:
            raise StorageError(f"cannot create a staging folder: {exc.strerror or exc}") from exc
        return path

    def discard_staging(self, owner: str, attempt: int | None = None) -> None:
        """Remove the staging folder of one attempt, or of every attempt when `attempt` is None."""
        for path in self._staging_of(owner):
            if attempt is None or int(path.suffix[1:]) == attempt:
                shutil.rmtree(path, ignore_errors=True)

    def _staging_of(self, owner: str) -> list[Path]:
        prefix = f"{check_key(owner)}."
        return [p for p in (self.root / STAGING).iterdir()
                if p.name.startswith(prefix) and p.name[len(prefix):].isdigit()]

    def publish_folder(self, folder: Path, prefix: str) -> None:
        """Move a complete staging folder to `prefix` in one rename, replacing what was there."""
        target = self._path(prefix.rstrip("/"))
        folder = Path(folder)
        try:
            for path in [folder, *folder.rglob("*")]:
                make_private(path)
                if path.is_file():
                    with open(path, "rb") as f:
                        os.fsync(f.fileno())
            target.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            if target.exists():
                # rename() cannot replace a non-empty folder: swap the old one out, then drop it.
                old = self.root / STAGING / f"old-{uuid.uuid4().hex}"
                os.replace(target, old)
                os.replace(folder, target)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(folder, target)
        except OSError as exc:
            raise StorageError(f"cannot publish {prefix}: {exc.strerror or exc}") from exc

    def sweep_staging(self, older_than_s: float = 3600.0) -> int:
        """Remove staging leftovers older than `older_than_s` (crashed writers); returns how many."""
        now, removed = time.time(), 0
        for path in (self.root / STAGING).iterdir():
            if now - path.stat().st_mtime > older_than_s:
                shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True)
                removed += 1
        return removed

    def staging_entries(self) -> list[str]:
        return sorted(p.name for p in (self.root / STAGING).iterdir())
