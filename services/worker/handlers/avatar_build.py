"""The avatar build job: photos (uploaded by the gateway) → the avatar folder, published atomically.

The science is `magicmirror.avatar.build_avatar`; this handler only forwards progress, builds in
the job's staging folder, publishes it as `avatars/<id>/` in one rename and updates the avatar
record. Args: services.platform.job_args.AvatarBuildArgs.
"""

from __future__ import annotations

import logging

from magicmirror.avatar import BuildOptions, build_avatar
from magicmirror.errors import InputError
from services.platform.avatars import AvatarState
from services.platform.job_args import AvatarBuildArgs
from services.platform.layout import avatar_prefix
from services.worker.context import Handler, JobContext

log = logging.getLogger(__name__)

# Share of the whole job each build stage takes (roughly, on the 6-view FaceGeo set), in the order
# the build first reports them ("write" starts before "caricature", which runs inside it).
STAGES = {"landmarks": 0.05, "coarse_fit": 0.10, "lighting": 0.05, "refinement": 0.35,
          "blendshapes": 0.10, "texture": 0.25, "write": 0.02, "caricature": 0.08}


def overall_progress(stage: str, fraction: float) -> float:
    """A stage's own 0..1 progress → 0..1 of the whole build (unknown stages count as done ones)."""
    done = 0.0
    for name, share in STAGES.items():
        if name == stage:
            return done + share * min(max(fraction, 0.0), 1.0)
        done += share
    return done


class AvatarBuildHandler(Handler):
    kind = "avatar.build"

    def run(self, ctx: JobContext) -> dict:
        job = ctx.job
        avatar_id = job.avatar_id or ""
        if ctx.avatars.get(avatar_id) is None:
            raise InputError(f"avatar {avatar_id} was deleted before it was built")
        args = AvatarBuildArgs.model_validate(job.args)
        photos = []
        for key in args.photos:
            path = ctx.storage.local_path(key)
            if path is None:
                raise InputError(f"uploaded photo {key} is missing from storage")
            photos.append(path)
        style = args.style
        if style == "reference":
            reference = ctx.storage.local_path(args.reference or "")
            if reference is None:
                raise InputError("the uploaded style reference image is missing from storage")
            style = f"reference:{reference}"
        options = BuildOptions(face_model=args.face_model, style=style, seed=args.seed or 0,
                               texture_size=args.texture_size, shape_style=args.shape_style)
        out = ctx.staging() / "avatar"
        ctx.progress("landmarks", 0.0)
        reported = [0.0]

        def progress(stage: str, fraction: float) -> None:
            # Never backwards: a stage that ends after a later one has started is shown as done.
            reported[0] = max(reported[0], 0.98 * overall_progress(stage, fraction))
            ctx.progress(stage, reported[0])

        doc = build_avatar(photos, out, ctx.settings.installation(), options, progress=progress)
        assets = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
        ctx.progress("publishing", 0.99)
        if ctx.avatars.get(avatar_id) is None:  # deleted while building: publish nothing
            raise InputError(f"avatar {avatar_id} was deleted while it was being built")
        ctx.storage.publish_folder(out, avatar_prefix(avatar_id))
        ctx.discard_staging()
        ctx.avatars.update(avatar_id, state=AvatarState.ready, assets=assets, error=None,
                           blendshape_names=list(doc.get("blendshape_names", [])))
        return {"assets": assets, "prefix": avatar_prefix(avatar_id), "warnings": doc.get("warnings", [])}

    def on_failed(self, ctx: JobContext, error: str) -> None:
        super().on_failed(ctx, error)
        if ctx.job.avatar_id:
            ctx.avatars.update(ctx.job.avatar_id, state=AvatarState.failed, error=error)
