"""Where face-model packs come from and go on this installation (settings-bound; used by
magicmirror.facemodel.library so that the science package itself never reads settings)."""

from __future__ import annotations

from pathlib import Path


def ict_source_path() -> Path:
    """The ICT-FaceKit Light .npz (MM_ICT_PATH)."""
    from magicmirror.settings import get_settings

    return Path(get_settings().ict_path)


def ict_pack_path() -> Path:
    """The built ICT pack in the cache (MM_CACHE_DIR/packs/ict.npz); never committed."""
    from magicmirror.settings import get_settings

    return Path(get_settings().cache_dir) / "packs" / "ict.npz"
