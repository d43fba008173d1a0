"""The avatar folder: build it from photos (build.py) and read it back (folder.py)."""

from magicmirror.avatar.build import BuildOptions, build_avatar
from magicmirror.avatar.folder import (
    AVATAR_JSON,
    BLENDSHAPES,
    REGULAR_GLB,
    REGULAR_OBJ,
    atomic_folder,
    read_avatar_json,
    read_blendshapes,
    read_cameras,
)

__all__ = ["AVATAR_JSON", "BLENDSHAPES", "REGULAR_GLB", "REGULAR_OBJ", "BuildOptions", "atomic_folder",
           "build_avatar", "read_avatar_json", "read_blendshapes", "read_cameras"]
