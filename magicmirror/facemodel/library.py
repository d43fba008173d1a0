"""Which face models exist and how to load them: "builtin" (packaged), "ict" (built once at set-up
from a local ICT-FaceKit Light copy, cached) or a path to any pack.

Where the ICT source and its built pack live is the caller's to say (an IctFiles, which the
settings give: magicmirror.settings.Settings.ict_files), as translation takes its weights_dir.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel
from magicmirror.facemodel.pack import FaceModel, load_pack, save_npz_atomic

BUILTIN = "builtin"
ICT = "ict"


@dataclass(frozen=True)
class IctFiles:
    """source: the ICT-FaceKit Light .npz; pack: where the pack built from it is cached (never committed)."""

    source: Path
    pack: Path

    def present(self) -> bool:
        return self.source.is_file() or self.pack.is_file()


def builtin_pack_path() -> Path:
    return Path(str(resources.files("magicmirror") / "data" / "builtin_pack.npz"))


@lru_cache(maxsize=1)
def load_builtin() -> FaceModel:
    """The packaged builtin pack (468-vertex MediaPipe topology); cached, treat as read-only."""
    return load_pack(builtin_pack_path())


def builtin_blendshapes() -> BlendshapeModel:
    """The builtin pack as a complete BlendshapeModel: b0 = its neutral (468, 3) cm, b_i - b0 = its
    53 expression modes; albedo all ones. What the live services warm up on and tests drive."""
    pack = load_builtin()
    return BlendshapeModel(
        b0=pack.neutral.astype(np.float32), deltas=pack.expression_modes.astype(np.float32),
        names=tuple(pack.expression_names), triangles=pack.triangles.astype(np.int32),
        landmark_triangles=pack.landmark_triangles.astype(np.int32),
        landmark_barycentric=pack.landmark_barycentric.astype(np.float32),
        albedo=np.ones(pack.n_vertices, np.float32), face_model=pack.name)


def default_face_model_name(ict: IctFiles | None) -> str:
    """"ict" when the ICT-FaceKit source or its built pack exists, else "builtin"."""
    return ICT if ict is not None and ict.present() else BUILTIN


def _stamp_of(path: Path) -> dict | None:
    """The build stamp stored in a pack's meta, or None when unreadable (reads only the meta entry)."""
    try:
        with np.load(path, allow_pickle=False) as d:
            return json.loads(str(d["meta"])).get("build")
    except (OSError, KeyError, ValueError):
        return None


def build_ict_cache(ict: IctFiles, force: bool = False) -> Path:
    """Build the ICT pack from ict.source into ict.pack. Skipped when a pack built by this code
    version against the current builtin is already there."""
    from magicmirror.facemodel.ict import build_ict_pack, build_stamp
    from magicmirror.facemodel.pack import save_pack

    if ict.pack.is_file() and not force and _stamp_of(ict.pack) == build_stamp(load_builtin()):
        return ict.pack
    if not ict.source.is_file():
        raise InputError(f"ICT-FaceKit source not found at {ict.source} (set MM_ICT_PATH)")
    save_pack(build_ict_pack(ict.source, load_builtin()), ict.pack)
    return ict.pack


@lru_cache(maxsize=4)
def _load_ict(ict: IctFiles) -> FaceModel:
    return load_pack(build_ict_cache(ict))


def load_face_model(name: str, ict: IctFiles | None = None) -> FaceModel:
    """"builtin" | "ict" | path to a pack .npz. The ICT pack (from `ict`, required for "ict") is
    built and cached on first use."""
    if name == BUILTIN:
        return load_builtin()
    if name == ICT:
        if ict is None:
            raise InputError("face model 'ict': this caller gave no ICT-FaceKit files (MM_ICT_PATH)")
        return _load_ict(ict)
    path = Path(name)
    if path.suffix == ".npz" and path.is_file():
        return load_pack(path)
    raise InputError(f"face model {name!r}: expected 'builtin', 'ict' or a path to a pack .npz")


def ict_head_path(ict: IctFiles) -> Path:
    """Where the ICT head's arrays (facemodel.ict_head) are cached, beside the ICT pack."""
    return ict.pack.with_name("ict_head.npz")


def build_ict_head_cache(ict: IctFiles, force: bool = False) -> Path:
    """Gather the ICT head's regions from ict.source into ict_head_path(ict) (skipped when a copy
    built by this code version is there); InputError without the source."""
    from magicmirror.facemodel.ict_head import HEAD_BUILD_VERSION, IctHeadSource, ict_head_arrays

    path = ict_head_path(ict)
    if path.is_file() and not force and _stamp_of(path) == {"version": HEAD_BUILD_VERSION}:
        return path
    if not ict.source.is_file():
        raise InputError(f"ICT-FaceKit source not found at {ict.source} (set MM_ICT_PATH): no ICT head")
    try:
        with np.load(ict.source, allow_pickle=False) as d:
            arrays = {k: d[k] for k in d.files}
    except (OSError, ValueError) as exc:
        raise InputError(f"{ict.source} is not an ICT-FaceKit Light .npz: {exc}") from exc
    src = ict_head_arrays(arrays)
    meta = {"build": {"version": HEAD_BUILD_VERSION}}
    save_npz_atomic(path, n_face=np.array(src.n_face), meta=np.array(json.dumps(meta)),
                    **{k: getattr(src, k) for k in IctHeadSource.ARRAYS})
    return path


@lru_cache(maxsize=2)
def load_ict_head(ict: IctFiles):
    """The ICT head's regions (facemodel.ict_head.IctHeadSource), built into the cache on first use."""
    from magicmirror.facemodel.ict_head import IctHeadSource

    path = build_ict_head_cache(ict)
    try:
        with np.load(path, allow_pickle=False) as d:
            return IctHeadSource(n_face=int(d["n_face"]), **{k: d[k] for k in IctHeadSource.ARRAYS})
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path} is not an ICT head cache: {exc}") from exc
