"""A recorded take (per-frame blendshape weights and head pose, as `magicmirror track --out` writes
them or the browser records them) played on the avatar's own rig: an animated GLB whose morph
targets keep their ARKit names."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats import take as takes
from magicmirror.formats.glb_animation import animate_rig_glb, blend_rig_glbs
from magicmirror.formats.take import TakeError
from services.gateway.deps import Services, ServicesDep, TenantDep
from services.gateway.errors import Conflict, TooLarge, Unprocessable
from services.gateway.routes.avatars import owned_avatar
from services.gateway.schemas import MAX_TAKE_BYTES, MAX_TAKE_FRAMES, TakeIn
from services.platform.avatars import Avatar, AvatarState
from services.platform.layout import avatar_file

router = APIRouter(prefix="/v1/avatars", tags=["avatars"])
GLB = {"caricature": ("caricature.glb", "regular.glb"), "regular": ("regular.glb",)}


def take_arrays(take: TakeIn) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(times (F,) s from 0, weights (F, 52) Apple order, rotations (F, 3, 3) and translations
    (F, 3) cm or None when no frame has a pose): formats.take reads and checks the body (lost frames
    hold the last tracked one); Unprocessable naming the field when it is not a take."""
    try:
        parsed = takes.from_dict(take.model_dump(exclude={"rig", "strength"}, exclude_none=True))
    except TakeError as exc:
        raise Unprocessable(str(exc)) from None
    rotations, translations = (parsed.rotations, parsed.translations) if parsed.has_pose else (None, None)
    return parsed.times - parsed.times[0], parsed.weights.astype(np.float32), rotations, translations


def _asset(services: Services, avatar: Avatar, name: str) -> bytes | None:
    path = services.storage.local_path(avatar_file(avatar.avatar_id, name)) \
        if name in avatar.assets else None
    return None if path is None else path.read_bytes()


def styled_caricature_glb(services: Services, avatar: Avatar, shape_style: str) -> bytes | None:
    """The avatar's caricature.glb translated again in `shape_style` (None when the avatar has no
    rig); Unprocessable for an unknown style, Conflict without translation weights."""
    from magicmirror.errors import InputError
    from magicmirror.translation.avatar import caricature_avatar
    from magicmirror.translation.serving import weights_dir_for
    from magicmirror.translation.styles import get_style

    try:
        get_style(shape_style)
    except InputError as exc:
        raise Unprocessable(f"shape_style: {exc}") from None
    rig = services.storage.local_path(avatar_file(avatar.avatar_id, "blendshapes.npz"))
    if rig is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        try:
            path = caricature_avatar(avatar_dir=rig.parent, out_dir=Path(tmp), shape_style=shape_style,
                                     weights_dir=weights_dir_for(avatar.face_model, services.settings.cache_dir))
        except InputError as exc:
            raise Conflict(f"avatar {avatar.avatar_id}: {exc}") from None
        if path is None:
            raise Conflict(f"avatar {avatar.avatar_id}: no translation weights for face model {avatar.face_model}")
        return path.read_bytes()


def rig_glb(services: Services, avatar: Avatar, rig: str, strength: float,
            shape_style: str | None = None) -> tuple[str, bytes]:
    """(the GLB's name, the rig GLB the take plays on): caricature.glb (in `shape_style` when given,
    at `strength`, blended with regular.glb), else regular.glb."""
    for name in GLB[rig]:
        glb = (styled_caricature_glb(services, avatar, shape_style) if name == "caricature.glb" and shape_style
               else _asset(services, avatar, name))
        if glb is None:
            continue
        if name == "caricature.glb" and shape_style:
            name = f"caricature.glb in {shape_style}"
        if not name.startswith("caricature.glb") or strength == 1.0:
            return name, glb
        regular = _asset(services, avatar, "regular.glb")
        if regular is None:
            raise Conflict(f"avatar {avatar.avatar_id} has no regular.glb: strength {strength} needs it "
                           "(send strength 1 for caricature.glb as it is)")
        try:
            return f"{name} at strength {strength:g}", blend_rig_glbs(regular, glb, strength)
        except ValueError as exc:
            raise Conflict(f"avatar {avatar.avatar_id}: {exc}; send strength 1") from None
    raise Conflict(f"avatar {avatar.avatar_id} has no {' or '.join(GLB[rig])} to play the take on")


@router.post(
    "/{avatar_id}/animation",
    response_class=Response,
    responses={
        200: {"content": {"model/gltf-binary": {}}, "description": "the animated GLB"},
        401: {},
        404: {},
        409: {},
        413: {},
        422: {},
    },
    summary="A recorded take (weights JSON) as an animated GLB of the avatar",
    description="The body is the take's weights JSON (the format `magicmirror track --out` writes; "
    "the browser's take downloads are the same). The answer is the avatar's caricature.glb "
    "(or regular.glb, `rig`; `strength` blends the two like the live slider; `shape_style` "
    "translates the rig again in another caricature shape style) with one LINEAR "
    f"animation of its ARKit-named morph weights and of the head's rotation and translation. "
    f"At most {MAX_TAKE_FRAMES} frames and "
    f"{MAX_TAKE_BYTES // 1_000_000} MB per take. The header X-MM-Rig names the GLB used.",
)
async def take_animation(avatar_id: str, take: TakeIn, services: ServicesDep, tenant: TenantDep) -> Response:
    avatar = owned_avatar(services, tenant, avatar_id)
    if avatar.state is not AvatarState.ready:
        raise Conflict(f"avatar {avatar_id} is {avatar.state}, not ready: wait for its build job "
                       f"{avatar.job_id} to finish")
    if len(take.frames) > MAX_TAKE_FRAMES:
        raise TooLarge(f"frames: at most {MAX_TAKE_FRAMES} per take (got {len(take.frames)}); "
                       "record a shorter take")

    def build() -> tuple[str, bytes]:
        times, weights, rotations, translations = take_arrays(take)
        name, glb = rig_glb(services, avatar, take.rig, take.strength, take.shape_style)
        try:
            return name, animate_rig_glb(glb, times, weights, APPLE_NAMES, rotations, translations=translations)
        except ValueError as exc:
            raise Unprocessable(f"take: {exc}") from None

    name, blob = await run_in_threadpool(build)
    return Response(blob, media_type="model/gltf-binary",
                    headers={"Content-Disposition": 'attachment; filename="take.glb"', "X-MM-Rig": name})
