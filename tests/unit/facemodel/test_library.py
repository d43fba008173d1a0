"""load_face_model / default_face_model_name: names, paths, bad input, the ICT fallback."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.facemodel import library
from magicmirror.facemodel.pack import save_pack
from magicmirror.settings import get_settings


@pytest.fixture
def settings_env(monkeypatch, tmp_path):
    def apply(**env):
        for k, v in env.items():
            monkeypatch.setenv(k, str(v))
        get_settings.cache_clear()

    yield apply
    get_settings.cache_clear()


def test_default_is_builtin_without_ict(settings_env, tmp_path):
    settings_env(MM_ICT_PATH=tmp_path / "missing.npz", MM_CACHE_DIR=tmp_path / "cache")
    ict = get_settings().ict_files()
    assert library.default_face_model_name(ict) == "builtin"
    assert library.default_face_model_name(None) == "builtin"
    with pytest.raises(InputError, match="MM_ICT_PATH"):
        library.build_ict_cache(ict)
    with pytest.raises(InputError, match="no ICT-FaceKit files"):
        library.load_face_model("ict")


def test_default_is_ict_when_source_present(settings_env, tmp_path):
    src = tmp_path / "ict.npz"
    src.write_bytes(b"")
    settings_env(MM_ICT_PATH=src, MM_CACHE_DIR=tmp_path / "cache")
    assert library.default_face_model_name(get_settings().ict_files()) == "ict"


def test_load_by_path_and_bad_names(tmp_path):
    builtin = library.load_face_model("builtin")
    save_pack(builtin, tmp_path / "copy.npz")
    copy = library.load_face_model(str(tmp_path / "copy.npz"))
    np.testing.assert_array_equal(copy.neutral, builtin.neutral)  # bit-exact: a saved and loaded copy
    with pytest.raises(InputError, match="expected 'builtin', 'ict'"):
        library.load_face_model("nonesuch")
    (tmp_path / "junk.npz").write_bytes(b"not a pack")
    with pytest.raises(InputError, match="not a face-model pack"):
        library.load_face_model(str(tmp_path / "junk.npz"))


def test_cli_pack_info(capsys):
    from magicmirror.cli.main import main

    assert main(["pack", "info", "--name", "builtin"]) == 0
    assert "468 vertices" in capsys.readouterr().out
    assert main(["pack", "info", "--name", "nonesuch"]) == 2


@pytest.mark.slow
def test_ict_cache_is_rebuilt_when_stale(settings_env, tmp_path):
    src = get_settings().ict_path
    if not src.is_file():
        pytest.skip(f"ICT-FaceKit Light not found at {src} (../shared is absent)")
    settings_env(MM_ICT_PATH=src, MM_CACHE_DIR=tmp_path / "cache")
    ict = get_settings().ict_files()
    out = library.build_ict_cache(ict)
    first = out.stat().st_mtime_ns
    assert library.build_ict_cache(ict) == out and out.stat().st_mtime_ns == first  # fresh: kept
    stale = library.load_pack(out)
    stale.meta["build"]["builtin_digest"] = "0" * 16
    save_pack(stale, out)
    stamped = out.stat().st_mtime_ns
    library.build_ict_cache(ict)
    assert out.stat().st_mtime_ns != stamped
    assert library.load_pack(out).meta["build"] == library._stamp_of(out)
