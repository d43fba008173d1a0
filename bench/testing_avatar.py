"""A ready avatar of a tenant built from the builtin face model, for tests and benchmarks.

`make_builtin_avatar` registers magicmirror.facemodel.library.builtin_blendshapes() as an avatar
record, with blendshapes.npz in storage where the gateway looks for it.
"""

from __future__ import annotations

from magicmirror.facemodel.blendshapes import save_blendshapes
from magicmirror.facemodel.library import builtin_blendshapes
from services.platform.avatars import Avatar, AvatarState, AvatarStore
from services.platform.layout import avatar_prefix


def make_builtin_avatar(r, storage, tenant: str, state: AvatarState = AvatarState.ready) -> Avatar:
    """Register an avatar (state as given) and, when ready, write its blendshapes.npz."""
    model = builtin_blendshapes()
    avatar = Avatar(tenant=tenant, state=state, face_model=model.face_model,
                    blendshape_names=list(model.names), assets=["blendshapes.npz"])
    if state == AvatarState.ready:
        staging = storage.staging_dir(f"live-test-{avatar.avatar_id}")
        save_blendshapes(model, staging / "blendshapes.npz")
        storage.publish_folder(staging, avatar_prefix(avatar.avatar_id))
    AvatarStore(r).create(avatar)
    return avatar
