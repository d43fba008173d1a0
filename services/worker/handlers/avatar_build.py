"""The avatar build job: photos (uploaded by the gateway) → the avatar folder, published atomically.

The science is `magicmirror.avatar.build_avatar`; this handler only loads the uploads, forwards
progress, builds in a staging folder, publishes it as `avatars/<id>/` in one rename and updates
the avatar record. Args: photos (storage keys), style, seed, face_model, texture_size.
"""

from __future__ import annotations

import importlib
import inspect
import logging
from pathlib import Path

from magicmirror.errors import InputError
from magicmirror.infra.avatars import AvatarState
from magicmirror.media.images import read_image
from services.worker.context import Handler, JobContext

log = logging.getLogger(__name__)


def avatar_prefix(avatar_id: str) -> str:
    return f"avatars/{avatar_id}"


def _build_function():
    try:
        module = importlib.import_module("magicmirror.avatar")
    except ModuleNotFoundError:
        module = None
    build = getattr(module, "build_avatar", None)
    if build is None:
        raise InputError("avatar building is not available in this installation (magicmirror.avatar)")
    return build


class AvatarBuildHandler(Handler):
    kind = "avatar.build"

    def run(self, ctx: JobContext) -> dict:
        job = ctx.job
        avatar_id = job.avatar_id or ""
        if ctx.avatars.get(avatar_id) is None:
            raise InputError(f"avatar {avatar_id} was deleted before it was built")
        build = _build_function()
        ctx.progress("loading photos", 0.01)
        photos = [self._load(ctx, key) for key in job.args.get("photos", [])]
        staging = ctx.staging()
        result = self._call(build, photos, staging, job.args,
                            lambda stage, fraction: ctx.progress(stage, 0.02 + 0.95 * fraction))
        assets = sorted(str(p.relative_to(staging)) for p in staging.rglob("*") if p.is_file())
        if not assets:
            raise RuntimeError("the avatar build wrote no files")
        ctx.progress("publishing", 0.98)
        if ctx.avatars.get(avatar_id) is None:  # deleted while building: publish nothing
            raise InputError(f"avatar {avatar_id} was deleted while it was being built")
        ctx.storage.publish_folder(staging, avatar_prefix(avatar_id))
        names = list(getattr(result, "blendshape_names", None) or
                     (result.get("blendshape_names", []) if isinstance(result, dict) else []))
        ctx.avatars.update(avatar_id, state=AvatarState.ready, assets=assets, blendshape_names=names,
                           error=None)
        return {"assets": assets, "prefix": avatar_prefix(avatar_id)}

    @staticmethod
    def _load(ctx: JobContext, key: str):
        path = ctx.storage.local_path(key)
        if path is None:
            raise InputError(f"uploaded photo {key} is missing from storage")
        return read_image(path)

    @staticmethod
    def _call(build, photos, out_dir: Path, args: dict, progress):
        """Call build_avatar with the options its signature takes (it may grow new ones)."""
        options = {k: args.get(k) for k in ("style", "seed", "face_model", "texture_size")
                   if args.get(k) is not None}
        accepted = inspect.signature(build).parameters
        kwargs = {k: v for k, v in options.items() if k in accepted}
        if "options" in accepted:
            kwargs["options"] = options
        if "progress" in accepted:
            kwargs["progress"] = progress
        return build(photos, out_dir, **kwargs)

    def on_failed(self, ctx: JobContext, error: str) -> None:
        super().on_failed(ctx, error)
        if ctx.job.avatar_id:
            ctx.avatars.update(ctx.job.avatar_id, state=AvatarState.failed, error=error)
