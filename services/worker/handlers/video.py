"""The offline video job (the paper's title task): a face video → the avatar's caricature acting it.

Per frame, the live pipeline's named steps (magicmirror.live.steps: landmarks → track); then the
weight sequence is translated to caricature vertices with temporal smoothing
(magicmirror.translation.avatar.translate_weights) where a trained translator exists for the
avatar's face model (else the regular face F(w) is used); then the outputs: weights.json (the
format `magicmirror track` writes and `magicmirror translate` reads) and weights.csv,
caricature_animated.glb (morph-target animation, textured like the avatar when it has a texture)
and preview.mp4 (input | caricature render). Args: video (storage key), avatar_id. Outputs go to
`jobs/<job_id>/`, published in one rename.
"""

from __future__ import annotations

import csv
import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError, MagicMirrorError
from magicmirror.media.video import frame_cap, iter_frames, probe_video
from magicmirror.settings import get_settings
from services.worker.context import Handler, JobContext

log = logging.getLogger(__name__)
PREVIEW_HEIGHT = 360
GREY = np.full((8, 8, 3), 200, np.uint8)


@dataclass
class Track:
    """Per-frame results of a video: weights (F, k), rotations (F, 3, 3), translations (F, 3) cm,
    lost (F,) bool; lost frames repeat the last pose and weights."""

    names: tuple[str, ...]
    fps: float
    times: list[float] = field(default_factory=list)
    weights: list[np.ndarray] = field(default_factory=list)
    rotations: list[np.ndarray] = field(default_factory=list)
    translations: list[np.ndarray] = field(default_factory=list)
    lost: list[bool] = field(default_factory=list)


def caricature_frames(model, weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """(F, k) weights -> ((F, n, 3) float32 cm vertices, translated?): the caricature where a
    trained translator exists for the face model, else the regular face F(w)."""
    try:
        from magicmirror.translation.avatar import translate_weights
        from magicmirror.translation.serving import Translator, weights_dir_for

        weights_dir = weights_dir_for(model.face_model, get_settings().cache_dir)  # ICT's: in the cache
        translator = Translator.create(model.face_model, weights_dir, threads=1)
    except (ImportError, MagicMirrorError, FileNotFoundError) as exc:
        log.warning("no caricature translator for %s (%s); the outputs use the regular face",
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


def track_video(path: Path, model, progress) -> Track:
    from magicmirror.live import steps
    from magicmirror.live.pipeline import default_camera
    from magicmirror.perception import VideoFaceTracker, create_landmarker
    from magicmirror.tracking import Tracker

    # Rate and length counted before any tracking: the gateway checked too, but a job can reach
    # the queue by another way, and a 120 s stream declared as 0 s must not cost 6 minutes here.
    info = probe_video(path, name=path.name)
    fps = info.fps if info.fps > 0 else 30.0
    face_tracker, tracker = VideoFaceTracker(create_landmarker(threads=1), max_faces=1), Tracker(model)
    state = tracker.new_state()
    camera = default_camera(info.width, info.height)
    out = Track(names=tuple(model.names), fps=fps)
    weights, R, t = np.zeros(len(model.names)), np.eye(3), np.zeros(3)
    for index, time_s, rgb in iter_frames(path, max_frames=frame_cap(info.fps)):
        result, state = steps.track_frame(tracker, state, steps.find_landmarks(face_tracker, rgb), camera)
        if not result.lost:
            weights, R, t = result.weights, result.R, result.t
        out.times.append(time_s)
        out.weights.append(np.asarray(weights, np.float64))
        out.rotations.append(np.asarray(R, np.float64))
        out.translations.append(np.asarray(t, np.float64))
        out.lost.append(bool(result.lost))
        if index % 10 == 0:
            progress("tracking", index / max(info.frame_count, index + 1))
    if not out.times:
        raise InputError("video: no frame decodes")
    if all(out.lost):
        raise InputError("video: no face found in any frame (film the face, well lit, facing the camera)")
    return out


def write_weights(track: Track, folder: Path) -> None:
    frames = [{"index": i, "time_s": round(t, 4), "lost": lost,
               "weights": [round(float(w), 5) for w in weights],
               "rotation": np.round(R, 6).tolist(), "translation_cm": np.round(tr, 4).tolist()}
              for i, (t, lost, weights, R, tr) in enumerate(zip(track.times, track.lost, track.weights,
                                                                track.rotations, track.translations,
                                                                strict=True))]
    doc = {"fps": track.fps, "names": list(track.names), "frames": frames}
    (folder / "weights.json").write_text(json.dumps(doc))
    with open(folder / "weights.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["frame", "time_s", "lost", *track.names])
        for i, (t, lost, weights) in enumerate(zip(track.times, track.lost, track.weights, strict=True)):
            writer.writerow([i, f"{t:.4f}", int(lost), *(f"{w:.5f}" for w in weights)])


def write_preview(vertices: np.ndarray, fps: float, video: Path, triangles, texture, folder: Path,
                  progress) -> None:
    """preview.mp4: each input frame beside the caricature (vertices (F, n, 3) cm) rendered from
    the front, at the same height; texture = (RGB, uv, triangle_uv)."""
    from magicmirror.texture.render import orbit_camera, render

    camera = orbit_camera(vertices[0], 0.0, size=PREVIEW_HEIGHT)
    writer = None
    try:
        for index, _, rgb in iter_frames(video):
            if index >= len(vertices):
                break
            scale = PREVIEW_HEIGHT / rgb.shape[0]
            left = cv2.resize(rgb, (max(2, round(rgb.shape[1] * scale / 2) * 2), PREVIEW_HEIGHT))
            right, _ = render(vertices[index], triangles, texture[1], texture[2], texture[0], camera)
            frame = np.concatenate([left, right], axis=1)
            if writer is None:
                writer = cv2.VideoWriter(str(folder / "preview.mp4"), cv2.VideoWriter_fourcc(*"mp4v"),
                                         fps, (frame.shape[1], frame.shape[0]))
                if not writer.isOpened():
                    raise RuntimeError("OpenCV cannot write MP4 here (no encoder)")
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
            if index % 10 == 0:
                progress("preview", index / len(vertices))
    finally:
        if writer is not None:
            writer.release()


class VideoHandler(Handler):
    kind = "video.translate"

    def run(self, ctx: JobContext) -> dict:
        from magicmirror.facemodel.blendshapes import load_blendshapes
        from magicmirror.facemodel.library import load_face_model
        from magicmirror.formats.glb_animation import write_animated_glb

        job = ctx.job
        avatar_id = job.args.get("avatar_id") or job.avatar_id
        if ctx.avatars.get(avatar_id) is None:
            raise InputError(f"avatar {avatar_id} was deleted")
        blendshapes = ctx.storage.local_path(f"avatars/{avatar_id}/blendshapes.npz")
        video = ctx.storage.local_path(job.args.get("video", ""))
        if blendshapes is None or video is None:
            raise InputError("the avatar's blendshapes or the uploaded video are missing from storage")
        model = load_blendshapes(blendshapes)
        pack = load_face_model(model.face_model)
        track = track_video(video, model, lambda s, f: ctx.progress(s, 0.05 + 0.55 * f))
        ctx.progress("translating", 0.6)
        frames, translated = caricature_frames(model, np.stack(track.weights))
        texture = avatar_texture(blendshapes.parent, pack)
        staging = ctx.staging()
        ctx.progress("writing weights", 0.66)
        write_weights(track, staging)
        ctx.progress("animated glb", 0.7)
        write_animated_glb(staging / "caricature_animated.glb", frames, model.triangles, track.fps,
                           texture=texture[0], uv=texture[1], triangle_uv=texture[2])
        write_preview(frames, track.fps, video, model.triangles, texture, staging,
                      lambda s, f: ctx.progress(s, 0.72 + 0.26 * f))
        assets = sorted(p.name for p in staging.iterdir() if p.is_file())
        ctx.progress("publishing", 0.99)
        if ctx.avatars.get(avatar_id) is None:  # deleted meanwhile: publish nothing
            raise InputError(f"avatar {avatar_id} was deleted while the video was processed")
        ctx.storage.publish_folder(staging, f"jobs/{job.job_id}")
        return {"assets": assets, "prefix": f"jobs/{job.job_id}", "frames": len(track.times),
                "lost_frames": int(sum(track.lost)), "caricature": translated}
