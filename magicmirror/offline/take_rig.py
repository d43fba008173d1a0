"""A take (formats.take) played on an avatar's caricature rig: what `magicmirror translate` writes.

The GLB is the one `POST /v1/avatars/{id}/animation` answers and the video job writes: the
avatar's rig with Apple's 52 ARKit-named morph targets (the whole head's parts too, when the avatar
has them) and one LINEAR animation of the take's weights and the head's rotation and translation
(formats.glb_animation.animate_rig_glb). The rig is the folder's caricature.glb; at another strength
it is blended with regular.glb (formats.glb_animation.blend_rig_glbs, as the live slider blends);
in another shape style the face rig is translated again (translation.caricature_avatar).

Beside it, caricature_frames.npz keeps the network's per-frame translation of the take (the live
service's translation, smoothing included): vertices the rig's linear blend only approximates.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from magicmirror.errors import InputError
from magicmirror.formats.take import Take, read_take

TAKE_GLB, TAKE_FRAMES = "caricature.glb", "caricature_frames.npz"


def rig_for_take(avatar_dir: Path, strength: float, shape_style: str | None,
                 weights_dir: Path | None) -> bytes:
    """The rig GLB a take plays on: caricature.glb at `strength` (1: as built; else blended with
    regular.glb), or the face rig translated again in `shape_style`. InputError naming what is missing."""
    from magicmirror.formats.glb_animation import blend_rig_glbs

    avatar_dir = Path(avatar_dir)
    if shape_style is not None:
        from magicmirror.translation import caricature_avatar

        with tempfile.TemporaryDirectory() as tmp:
            path = caricature_avatar(avatar_dir=avatar_dir, out_dir=Path(tmp), weights_dir=weights_dir,
                                     strength=strength, shape_style=shape_style)
            if path is None:
                raise InputError(f"--avatar {avatar_dir}: no translation weights to draw shape style {shape_style}")
            return path.read_bytes()
    caricature = avatar_dir / "caricature.glb"
    if not caricature.is_file():
        raise InputError(f"--avatar {avatar_dir}: no caricature.glb (build the avatar with translation weights)")
    if strength == 1.0:
        return caricature.read_bytes()
    regular = avatar_dir / "regular.glb"
    if not regular.is_file():
        raise InputError(f"--avatar {avatar_dir}: no regular.glb, which strength {strength:g} blends with")
    try:
        return blend_rig_glbs(regular.read_bytes(), caricature.read_bytes(), strength)
    except ValueError as exc:
        raise InputError(f"--avatar {avatar_dir}: {exc}") from None


def take_glb(rig: bytes, take: Take, name: str = "take") -> bytes:
    """The rig GLB with the take as one animation: Apple-named weights, head rotation and
    translation (when the take has a pose), times from the take's first frame."""
    from magicmirror.formats.glb_animation import animate_rig_glb

    return animate_rig_glb(rig, take.times - take.times[0], take.weights, take.names,
                           take.rotations if take.has_pose else None, name=name,
                           translations=take.translations if take.has_pose else None)


def translate_take(avatar_dir: Path, take_path: Path, out_dir: Path, strength: float = 1.0,
                   weights_dir: Path | None = None, shape_style: str | None = None) -> dict:
    """OUT/caricature.glb (take_glb on rig_for_take) and OUT/caricature_frames.npz (vertices (F, n, 3)
    float32 cm, the network's per-frame translation; fps). Returns a summary."""
    from magicmirror.facemodel.blendshapes import load_blendshapes
    from magicmirror.translation.avatar import read_weights_json, translate_weights
    from magicmirror.translation.serving import Translator

    avatar_dir, out_dir = Path(avatar_dir), Path(out_dir)
    take = read_take(take_path)
    glb = take_glb(rig_for_take(avatar_dir, strength, shape_style, weights_dir), take)
    rig = load_blendshapes(avatar_dir / "blendshapes.npz")
    weights, fps = read_weights_json(take_path, rig.names)
    translator = Translator.create(rig.face_model, weights_dir, strength=strength, shape_style=shape_style)
    frames = translate_weights(translator, rig, weights, strength)
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_atomic(out_dir / TAKE_GLB, glb)
    tmp = out_dir / (TAKE_FRAMES + ".part.npz")
    np.savez_compressed(tmp, vertices=frames.astype(np.float32), fps=np.float32(fps))
    os.replace(tmp, out_dir / TAKE_FRAMES)
    return {"frames": take.n_frames, "fps": take.fps, "n_vertices": int(frames.shape[1]),
            "shape_style": translator.shape_style, "rig_targets": len(take.names),
            "pose": take.has_pose, "out": str(out_dir)}


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)
