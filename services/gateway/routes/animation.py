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

from magicmirror.formats.glb_animation import animate_rig_glb, blend_rig_glbs
from magicmirror.infra.avatars import Avatar, AvatarState
from services.gateway.deps import Services, ServicesDep, TenantDep
from services.gateway.errors import Conflict, TooLarge, Unprocessable
from services.gateway.routes.avatars import avatar_prefix, owned_avatar
from services.gateway.schemas import MAX_TAKE_BYTES, MAX_TAKE_FRAMES, TakeIn

router = APIRouter(prefix="/v1/avatars", tags=["avatars"])
GLB = {"caricature": ("caricature.glb", "regular.glb"), "regular": ("regular.glb",)}


def take_arrays(take: TakeIn) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(times (F,) s from 0, weights (F, len(names)), rotations (F, 3, 3) or None when no frame has
    a pose). Lost frames hold the last tracked frame (the first tracked one before it); Unprocessable
    naming the frame when one is inconsistent."""
    n = len(take.names)
    if len(set(take.names)) != n:
        raise Unprocessable("names: each blendshape name may appear once")
    weights: list[np.ndarray | None] = []
    rotations: list[np.ndarray | None] = []
    for i, frame in enumerate(take.frames):
        tracked = not frame.lost and frame.weights is not None
        if tracked and len(frame.weights) != n:
            raise Unprocessable(f"frames.{i}.weights: {len(frame.weights)} values for {n} names")
        weights.append(np.asarray(frame.weights, np.float32) if tracked else None)
        rotation = None
        if tracked and frame.pose is not None:
            rotation = np.asarray(frame.pose.rotation, np.float64)
            if rotation.shape != (3, 3) or np.abs(rotation.T @ rotation - np.eye(3)).max() > 0.05 \
                    or np.linalg.det(rotation) <= 0:
                raise Unprocessable(f"frames.{i}.pose.rotation: not a 3×3 rotation matrix")
        rotations.append(rotation)
    if all(w is None for w in weights):
        raise Unprocessable("frames: no frame of the take has a tracked face (all lost)")
    times = [f.time for f in take.frames]
    if all(t is None for t in times):
        t = np.arange(len(times), dtype=np.float64) / take.fps
    elif any(t is None for t in times):
        raise Unprocessable("frames.time: give a time for every frame or for none (then index / fps)")
    else:
        t = np.asarray(times, np.float64)
        bad = np.flatnonzero(np.diff(t) <= 0)
        if len(bad):
            raise Unprocessable(f"frames.{bad[0] + 1}.time: {t[bad[0] + 1]} s is not after the frame before")
    has_pose = any(r is not None for r in rotations)
    return (t - t[0], _held(weights), _held(rotations) if has_pose else None)


def _held(values: list[np.ndarray | None]) -> np.ndarray:
    """Fill the gaps of a per-frame list: forward from the last value, the first value before it."""
    first = next(v for v in values if v is not None)
    out, last = [], first
    for v in values:
        last = v if v is not None else last
        out.append(last)
    return np.stack(out)


def _asset(services: Services, avatar: Avatar, name: str) -> bytes | None:
    path = services.storage.local_path(f"{avatar_prefix(avatar.avatar_id)}/{name}") \
        if name in avatar.assets else None
    return None if path is None else path.read_bytes()


def styled_caricature_glb(services: Services, avatar: Avatar, shape_style: str) -> bytes | None:
    """The avatar's caricature.glb translated again in `shape_style` (None when the avatar has no
    rig); Unprocessable for an unknown style, Conflict without translation weights."""
    from magicmirror.errors import InputError
    from magicmirror.settings import get_settings
    from magicmirror.translation.avatar import caricature_avatar
    from magicmirror.translation.serving import weights_dir_for
    from magicmirror.translation.styles import get_style

    try:
        get_style(shape_style)
    except InputError as exc:
        raise Unprocessable(f"shape_style: {exc}") from None
    rig = services.storage.local_path(f"{avatar_prefix(avatar.avatar_id)}/blendshapes.npz")
    if rig is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        try:
            path = caricature_avatar(avatar_dir=rig.parent, out_dir=Path(tmp), shape_style=shape_style,
                                     weights_dir=weights_dir_for(avatar.face_model, get_settings().cache_dir))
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


@router.post("/{avatar_id}/animation", response_class=Response, responses={
    200: {"content": {"model/gltf-binary": {}}, "description": "the animated GLB"},
    401: {}, 404: {}, 409: {}, 413: {}, 422: {}},
    summary="A recorded take (weights JSON) as an animated GLB of the avatar",
    description="The body is the take's weights JSON (the format `magicmirror track --out` writes; "
                "the browser's take downloads are the same). The answer is the avatar's caricature.glb "
                "(or regular.glb, `rig`; `strength` blends the two like the live slider; `shape_style` "
                "translates the rig again in another caricature shape style) with one LINEAR "
                f"animation of its ARKit-named morph weights and of the head's rotation. At most {MAX_TAKE_FRAMES} frames and "
                f"{MAX_TAKE_BYTES // 1_000_000} MB per take. The header X-MM-Rig names the GLB used.")
async def take_animation(avatar_id: str, take: TakeIn, services: ServicesDep, tenant: TenantDep) -> Response:
    avatar = owned_avatar(services, tenant, avatar_id)
    if avatar.state is not AvatarState.ready:
        raise Conflict(f"avatar {avatar_id} is {avatar.state}, not ready: wait for its build job "
                       f"{avatar.job_id} to finish")
    if len(take.frames) > MAX_TAKE_FRAMES:
        raise TooLarge(f"frames: at most {MAX_TAKE_FRAMES} per take (got {len(take.frames)}); "
                       "record a shorter take")

    def build() -> tuple[str, bytes]:
        times, weights, rotations = take_arrays(take)
        name, glb = rig_glb(services, avatar, take.rig, take.strength, take.shape_style)
        try:
            return name, animate_rig_glb(glb, times, weights, take.names, rotations)
        except ValueError as exc:
            raise Unprocessable(f"take: {exc}") from None

    name, blob = await run_in_threadpool(build)
    return Response(blob, media_type="model/gltf-binary",
                    headers={"Content-Disposition": 'attachment; filename="take.glb"', "X-MM-Rig": name})
