"""An avatar built from the builtin face model: tests, benchmarks and the services' warm-up.

The builtin pack's neutral face and its 53 expression modes are a complete BlendshapeModel
(b0 = neutral, b_i - b0 = expression mode i); `make_builtin_avatar` registers it as a ready
avatar of a tenant, with blendshapes.npz in storage where the gateway looks for it.
"""

from __future__ import annotations

import numpy as np

from magicmirror.facemodel.blendshapes import BlendshapeModel, save_blendshapes
from magicmirror.facemodel.library import load_builtin
from magicmirror.infra.avatars import Avatar, AvatarState, AvatarStore


def builtin_blendshapes() -> BlendshapeModel:
    pack = load_builtin()
    return BlendshapeModel(
        b0=pack.neutral.astype(np.float32), deltas=pack.expression_modes.astype(np.float32),
        names=tuple(pack.expression_names), triangles=pack.triangles.astype(np.int32),
        landmark_triangles=pack.landmark_triangles.astype(np.int32),
        landmark_barycentric=pack.landmark_barycentric.astype(np.float32),
        albedo=np.ones(pack.n_vertices, np.float32), face_model=pack.name)


def make_builtin_avatar(r, storage, tenant: str, state: AvatarState = AvatarState.ready) -> Avatar:
    """Register an avatar (state as given) and, when ready, write its blendshapes.npz."""
    model = builtin_blendshapes()
    avatar = Avatar(tenant=tenant, state=state, face_model=model.face_model,
                    blendshape_names=list(model.names), assets=["blendshapes.npz"])
    if state == AvatarState.ready:
        staging = storage.staging_dir(f"live-test-{avatar.avatar_id}")
        save_blendshapes(model, staging / "blendshapes.npz")
        storage.publish_folder(staging, f"avatars/{avatar.avatar_id}")
    AvatarStore(r).create(avatar)
    return avatar
