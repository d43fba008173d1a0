"""The avatar folder: what a build writes and how to read it back.

DIR/avatar.json    summary: face model, counts, names, per-view pose and visibility, cameras, errors,
                   timings (timings_s wall, timings_cpu_s process time, per stage), warnings (schema below,
                   AVATAR_SCHEMA_VERSION)
DIR/regular.glb    b0 with ARKit-named morph targets (mesh.extras.targetNames)
DIR/regular.obj    b0 (+ regular.mtl)
DIR/blendshapes.npz the BlendshapeModel (magicmirror.facemodel.blendshapes) for the other services
A folder is written whole into a temporary sibling and renamed into place, so DIR is either the old
avatar, the new one, or absent — never half-written.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from magicmirror.errors import InputError
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes

AVATAR_JSON, REGULAR_GLB, REGULAR_OBJ, BLENDSHAPES = "avatar.json", "regular.glb", "regular.obj", "blendshapes.npz"
AVATAR_SCHEMA_VERSION = 1


@contextmanager
def atomic_folder(out_dir: Path) -> Iterator[Path]:
    """Yield an empty temporary folder beside out_dir; on success it replaces out_dir, on any
    exception it is deleted and out_dir is left as it was."""
    out_dir = Path(out_dir).resolve()
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".part", dir=out_dir.parent))
    os.chmod(tmp, 0o755)  # mkdtemp makes it private; the avatar folder is an ordinary folder
    try:
        yield tmp
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".old", dir=out_dir.parent))
            os.replace(out_dir, old / "previous")
            os.replace(tmp, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_json(path: Path, data: dict) -> None:
    Path(path).write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")


def read_avatar_json(avatar_dir: Path) -> dict:
    """DIR/avatar.json as a dict; InputError naming the folder when it is not an avatar."""
    path = Path(avatar_dir) / AVATAR_JSON
    if not path.is_file():
        raise InputError(f"{avatar_dir}: no {AVATAR_JSON} (is this an avatar folder?)")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is not valid JSON: {exc}") from exc


def read_blendshapes(avatar_dir: Path) -> BlendshapeModel:
    """DIR/blendshapes.npz as a BlendshapeModel."""
    return load_blendshapes(Path(avatar_dir) / BLENDSHAPES)


def read_cameras(avatar_dir: Path) -> list:
    """The refined ViewCamera of each photo, in input order."""
    from magicmirror.reconstruction.camera import ViewCamera

    return [ViewCamera.from_dict(v["camera"]) for v in read_avatar_json(avatar_dir)["views"]]
