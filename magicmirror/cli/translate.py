"""`magicmirror translate --avatar DIR --weights weights.json --out OUT [--strength S] [--shape-style NAME]`: the
take on the avatar's caricature rig (OUT/caricature.glb: Apple's 52 ARKit-named morph targets, the take's weights
and head pose as one animation, offline.take_rig) and the network's per-frame vertices (OUT/caricature_frames.npz)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from magicmirror.errors import InputError
from magicmirror.settings import get_settings
from magicmirror.translation.smoothing import MAX_STRENGTH


def run(args: argparse.Namespace) -> int:
    from magicmirror.facemodel.blendshapes import load_blendshapes
    from magicmirror.offline.take_rig import translate_take
    from magicmirror.translation.serving import weights_dir_for
    from magicmirror.translation.styles import get_style

    if args.shape_style is not None:
        get_style(args.shape_style)  # InputError naming the choices
    avatar = Path(args.avatar)
    if not avatar.is_dir():
        raise InputError(f"--avatar {avatar}: not a folder")
    if not 0.0 <= args.strength <= MAX_STRENGTH:
        raise InputError(f"--strength {args.strength}: must be in [0, {MAX_STRENGTH:g}]")
    rig = load_blendshapes(avatar / "blendshapes.npz")
    weights_dir = Path(args.model_weights) if args.model_weights else weights_dir_for(
        rig.face_model, get_settings().cache_dir)
    summary = translate_take(avatar, Path(args.weights), Path(args.out), args.strength, weights_dir, args.shape_style)
    print(json.dumps(summary))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("translate", help="play a take on the avatar's caricature rig (animated GLB)")
    p.add_argument("--avatar", required=True, help="avatar folder (blendshapes.npz)")
    p.add_argument("--weights", required=True, help="a take: tracking's weights.json or .csv")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--strength", type=float, default=1.0, help=f"exaggeration in [0, {MAX_STRENGTH:g}]; 1 = trained mapping"
    )
    p.add_argument("--shape-style", help="caricature shape style (`magicmirror styles`; default classic)")
    p.add_argument("--model-weights", help="translation weights folder (default: shipped / cache)")
    p.set_defaults(func=run)
