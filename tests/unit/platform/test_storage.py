"""Local storage: atomic writes, folder publish by rename, staging clean-up, safe keys."""

from __future__ import annotations

import os
import time

import pytest

from services.platform.storage import LocalStorage, StorageError, check_key


def test_put_get_list_delete(tmp_path):
    store = LocalStorage(tmp_path)
    store.put_bytes("a/b/c.txt", b"hello")
    assert store.get_bytes("a/b/c.txt") == b"hello" and store.size("a/b/c.txt") == 5
    assert store.list("a") == ["a/b/c.txt"] and store.exists("a/b/c.txt")
    store.delete_prefix("a")
    assert store.list("a") == [] and not store.exists("a/b/c.txt")
    assert store.staging_entries() == []
    with pytest.raises(KeyError):
        store.get_bytes("a/b/c.txt")


@pytest.mark.parametrize("key", ["../x", "a/../../x", "/abs", ".hidden", "a//b", "a/.staging", ""])
def test_unsafe_keys_are_refused(key):
    with pytest.raises(ValueError):
        check_key(key)


def test_publish_replaces_a_folder_whole(tmp_path):
    store = LocalStorage(tmp_path)
    first = store.staging_dir("job1")
    (first / "x.bin").write_bytes(b"1")
    (first / "y.bin").write_bytes(b"1")
    store.publish_folder(first, "avatars/a1")
    second = store.staging_dir("job2")
    (second / "x.bin").write_bytes(b"2")
    store.publish_folder(second, "avatars/a1")
    assert store.list("avatars/a1") == ["avatars/a1/x.bin"]  # y.bin of the old set is gone
    assert store.get_bytes("avatars/a1/x.bin") == b"2"
    assert store.staging_entries() == []


def test_staging_for_a_retry_starts_empty_and_sweep_removes_stale(tmp_path):
    store = LocalStorage(tmp_path)
    (store.staging_dir("job1", 1) / "partial").write_bytes(b"crashed attempt")
    assert list(store.staging_dir("job1", 2).iterdir()) == []
    assert store.staging_entries() == ["job1.2"]
    store.staging_dir("job1", 3)  # a later attempt (another worker) ...
    store.discard_staging("job1", 2)  # ... is untouched when a stalled attempt cleans up
    assert store.staging_entries() == ["job1.3"]
    old = store.staging_dir("job2")
    past = time.time() - 7200
    os.utime(old, (past, past))
    assert store.sweep_staging(older_than_s=3600) == 1
    assert store.staging_entries() == ["job1.3"]


def test_unwritable_target_raises_storage_error(tmp_path):
    store = LocalStorage(tmp_path)
    store.put_bytes("avatars", b"a file where a folder should be")
    with pytest.raises(StorageError, match="cannot write avatars/x"):
        store.put_bytes("avatars/x/y.bin", b"data")
    folder = store.staging_dir("j")
    (folder / "f").write_bytes(b"1")
    with pytest.raises(StorageError, match="cannot publish"):
        store.publish_folder(folder, "avatars/x")
