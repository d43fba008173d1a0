"""The offline video job (the paper's title task): a face video -> the avatar acting it.

The tracking is magicmirror.offline.track, the same orchestrator `magicmirror track` runs (so the
same video gives the same weights): the driver calibrated on a neutral second (args.calibrate_at,
default the first), then per-frame pose and Apple's 52 weights. Outputs, in `jobs/<job_id>/`
published in one rename: weights.json and weights.csv (formats.take, what `track --out/--csv`
write and POST /animation, `translate` and `track --vmc` read); caricature_animated.glb (the
avatar's caricature rig, ARKit-named targets, with the take's weights, head rotation and
translation, like POST /animation); preview.mp4 (H.264: input | the caricature, turning with the
head). Args: video (storage key), avatar_id, calibrate_at (s).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import cv2
import numpy as np
from pydantic import ValidationError

from magicmirror.errors import InputError, MagicMirrorError
from magicmirror.media.video import iter_frames, probe_video
from services.platform.job_args import VideoTranslateArgs
from services.platform.layout import avatar_file, job_prefix
from services.worker.context import Handler, JobContext

log = logging.getLogger(__name__)
PREVIEW_HEIGHT = 360
GREY = np.full((8, 8, 3), 200, np.uint8)
RIGS = ("caricature.glb", "regular.glb")


def caricature_frames(model, weights: np.ndarray, cache_dir: Path) -> tuple[np.ndarray, bool]:
    """(F, k) weights in the rig's names -> ((F, n, 3) float32 cm vertices, translated?): the
    caricature where a trained translator exists for the face model (ICT's are trained into
    cache_dir), else the regular face F(w)."""
    from magicmirror.translation.avatar import translate_weights
    from magicmirror.translation.serving import Translator, weights_dir_for

    try:
        translator = Translator.create(model.face_model, weights_dir_for(model.face_model, cache_dir), threads=1)
    except (MagicMirrorError, FileNotFoundError) as exc:
        log.warning("no caricature translator for %s (%s); the preview uses the regular face",
                    model.face_model, exc)
        return model.evaluate(weights.astype(np.float32)).astype(np.float32), False
    return translate_weights(translator, model, weights).astype(np.float32), True


def avatar_texture(avatar_dir: Path, pack) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(texture RGB, uv, triangle_uv): the avatar's own (texture.png + regular.obj UVs) when it has
    one, else a flat grey on the face model's UVs."""
    from magicmirror.translation.avatar import read_obj_uv

    png, uvs = avatar_dir / "texture.png", read_obj_uv(avatar_dir / "regular.obj")
    image = cv2.imread(str(png), cv2.IMREAD_COLOR) if png.is_file() and uvs is not None else None
    if image is None:
        return GREY, pack.uv, pack.triangle_uv
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB), *uvs


def track_options(avatar_dir: Path, calibrate_at: float):
    """The orchestrator's options for this job: the avatar's cameras' focal ratio (as `track
    --avatar` takes it) and the job's calibrate_at (s, validated by VideoTranslateArgs)."""
    from magicmirror.offline.track import VideoTrackOptions, avatar_focal_ratio

    try:
        doc = json.loads((avatar_dir / "avatar.json").read_text())
    except (OSError, ValueError):
        doc = {}
    return VideoTrackOptions(calibrate_at_s=calibrate_at, focal_ratio=avatar_focal_ratio(doc))


def track_counted(video: Path, model_dir: Path, options, progress):
    """offline.track.track_video after the video's rate and length are counted (InputError over the
    limits): the gateway checked too, but a job can reach the queue by another way, and a 120 s
    stream declared as 0 s must not cost minutes of tracking here."""
    from magicmirror.offline.track import track_video

    probe_video(video, name="video")
    return track_video(video, model_dir, options, progress)


def animated_rig(avatar_dir: Path, take) -> bytes:
    """The avatar's caricature rig (regular without one) playing the take: ARKit-named morph
    weights, head rotation and translation (formats.glb_animation.animate_rig_glb)."""
    from magicmirror.formats.glb_animation import animate_rig_glb

    rig = next((avatar_dir / n for n in RIGS if (avatar_dir / n).is_file()), None)
    if rig is None:
        raise InputError("the avatar has no caricature.glb or regular.glb to play the video on")
    return animate_rig_glb(rig.read_bytes(), take.times - take.times[0], take.weights, take.names,
                           take.rotations if take.has_pose else None, name="performance",
                           translations=take.translations)


class VideoHandler(Handler):
    kind = "video.translate"

    def run(self, ctx: JobContext) -> dict:
        from magicmirror.facemodel.arkit import ArkitMap
        from magicmirror.facemodel.blendshapes import load_blendshapes
        from magicmirror.facemodel.library import load_face_model
        from magicmirror.formats import take as takes
        from magicmirror.offline.preview import write_preview
        job = ctx.job
        try:
            args = VideoTranslateArgs.model_validate(job.args)
        except ValidationError as exc:
            raise InputError(f"video job arguments: {exc.errors()[0]['loc']} {exc.errors()[0]['msg']}") from None
        avatar_id = args.avatar_id
        if ctx.avatars.get(avatar_id) is None:
            raise InputError(f"avatar {avatar_id} was deleted")
        blendshapes = ctx.storage.local_path(avatar_file(avatar_id, "blendshapes.npz"))
        video = ctx.storage.local_path(args.video)
        if blendshapes is None or video is None:
            raise InputError("the avatar's blendshapes or the uploaded video are missing from storage")
        avatar_dir = blendshapes.parent
        model = load_blendshapes(blendshapes)
        take, _, _ = track_counted(video, ctx.settings.model_dir, track_options(avatar_dir, args.calibrate_at),
                                   lambda s, f: ctx.progress(s, 0.05 + 0.55 * f))
        if take.lost.all():
            raise InputError("video: no face found in any frame (film the face, well lit, facing the camera)")
        ctx.progress("translating", 0.6)
        frames, translated = caricature_frames(
            model, ArkitMap.of(model.names).weights_from_apple(take.weights), ctx.settings.cache_dir
        )
        staging = ctx.staging()
        ctx.progress("writing weights", 0.66)
        takes.write_json(take, staging / "weights.json")
        takes.write_csv(take, staging / "weights.csv")
        ctx.progress("animated glb", 0.7)
        (staging / "caricature_animated.glb").write_bytes(animated_rig(avatar_dir, take))
        write_preview(
            staging / "preview.mp4",
            (rgb for _, _, rgb in iter_frames(video)),
            frames,
            take.rotations,
            take.fps,
            model.triangles,
            avatar_texture(avatar_dir, load_face_model(model.face_model, ctx.settings.ict_files())),
            PREVIEW_HEIGHT,
            lambda f: ctx.progress("preview", 0.72 + 0.26 * f),
        )
        assets = sorted(p.name for p in staging.iterdir() if p.is_file())
        ctx.progress("publishing", 0.99)
        if ctx.avatars.get(avatar_id) is None:  # deleted meanwhile: publish nothing
            raise InputError(f"avatar {avatar_id} was deleted while the video was processed")
        ctx.storage.publish_folder(staging, job_prefix(job.job_id))
        return {"assets": assets, "prefix": job_prefix(job.job_id), "frames": take.n_frames,
                "lost_frames": int(take.lost.sum()), "caricature": translated}
