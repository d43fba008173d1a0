"""`magicmirror avatar build PHOTO... --out DIR`: photos of one person -> an avatar folder."""

from __future__ import annotations

import argparse
import json
import sys

from magicmirror.settings import get_settings


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("avatar", help="build an avatar from photos")
    sub = parser.add_subparsers(dest="avatar_command", required=True)
    build = sub.add_parser("build", help="photos (2-12, one person, neutral, several angles) -> avatar folder")
    build.add_argument("photos", nargs="+", help="photo files")
    build.add_argument("--out", required=True, help="avatar folder to write (replaced atomically)")
    build.add_argument("--face-model", default=None,
                       help="builtin | ict | path to a pack .npz (default: ict when present, else builtin)")
    build.add_argument("--style", default=None,
                       help="caricature texture style: NAME | random | reference:IMAGE | onnx:MODEL.onnx | "
                            "none (photo texture); default: the build's (cel)")
    build.add_argument("--seed", type=int, default=0, help="seed for the random style")
    build.add_argument("--shape-style", default=None,
                       help="caricature shape style of caricature.glb (`magicmirror styles`; default classic)")
    build.add_argument("--texture-size", type=int, choices=(1024, 2048), default=1024)
    build.add_argument("--quiet", action="store_true", help="no progress on stderr")
    build.set_defaults(func=_build)


def _build(args: argparse.Namespace) -> int:
    from magicmirror.avatar.build import BuildOptions, build_avatar

    def progress(stage: str, fraction: float) -> None:
        if not args.quiet:
            print(f"{stage:>18s} {fraction * 100:5.1f}%", file=sys.stderr)

    options = BuildOptions(face_model=args.face_model, style=args.style or BuildOptions.style, seed=args.seed,
                           texture_size=args.texture_size, shape_style=args.shape_style)
    doc = build_avatar(args.photos, args.out, get_settings().installation(), options, progress)
    for w in doc["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    print(json.dumps({k: doc[k] for k in ("face_model", "n_vertices", "n_blendshapes", "refined",
                                          "reprojection_error_iod_before", "reprojection_error_iod_after")}))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0
