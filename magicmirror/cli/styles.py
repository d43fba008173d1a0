"""`magicmirror styles [--json]`: the caricature shape styles (magicmirror.translation.styles)."""

from __future__ import annotations

import argparse
import json


def run(args: argparse.Namespace) -> int:
    from magicmirror.translation.styles import style_names, style_summary

    styles = [style_summary(name) for name in style_names()]
    if args.json:
        print(json.dumps({"shape_styles": styles}, indent=1))
    else:
        for s in styles:
            print(f"{s['name']:10s} {'(default) ' if s['default'] else ''}{s['description']}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("styles", help="list the caricature shape styles (--shape-style values)")
    p.add_argument("--json", action="store_true", help="as JSON: name, description, gains, common change")
    p.set_defaults(func=run)
