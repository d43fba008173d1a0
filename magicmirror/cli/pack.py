"""`magicmirror pack build-builtin|build-ict|info`: generate or inspect face-model packs.

build-builtin regenerates the committed builtin pack from scikit-image's astronaut photo: a
maintainer's step, so scikit-image is in the dev extras (`make test`), not in what `make run` installs.
"""

from __future__ import annotations

from pathlib import Path

from magicmirror.settings import get_settings


def _run(args) -> int:
    from magicmirror.facemodel import library

    ict = get_settings().ict_files()

    if args.action == "build-builtin":
        from magicmirror.facemodel.builtin_generator import main as generate

        return generate([str(args.out)] if args.out else [], get_settings().model_dir)
    if args.action == "build-ict":
        if args.if_present and not ict.source.is_file():
            print(f"skipped: no ICT-FaceKit source at {ict.source} (MM_ICT_PATH)")
            return 0
        path = library.build_ict_cache(ict, force=args.force)
        print(f"ok {path}")
        return 0
    model = library.load_face_model(args.name or library.default_face_model_name(ict), ict)
    print(f"{model.name}: {model.n_vertices} vertices, {len(model.triangles)} triangles, "
          f"{len(model.identity_modes)} identity modes, {len(model.expression_names)} expressions; "
          f"source: {model.meta.get('source', '?')}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("pack", help="build or inspect face-model packs (builtin, ict)")
    p.add_argument("action", choices=["build-builtin", "build-ict", "info"],
                   help="build-builtin needs the dev extras (scikit-image's astronaut photo)")
    p.add_argument("--out", type=Path, help="build-builtin: output .npz (default: the packaged file)")
    p.add_argument("--force", action="store_true", help="build-ict: rebuild even if cached")
    p.add_argument("--if-present", action="store_true",
                   help="build-ict: succeed quietly when the ICT-FaceKit source is absent (set-up)")
    p.add_argument("--name", help="info: builtin | ict | path (default: the default model)")
    p.set_defaults(func=_run)
