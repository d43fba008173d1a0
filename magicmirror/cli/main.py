"""Entry point: builds the argument parser from the subcommand modules and maps user errors to exit 2."""

from __future__ import annotations

import argparse
import importlib
import sys

from magicmirror.errors import MagicMirrorError

# Each module defines register(subparsers) and sets `func` on its parser.
SUBCOMMANDS = ("models", "pack", "landmarks", "avatar", "track", "live", "translate", "styles", "train")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="magicmirror", description="Magic Mirror: photos and video to an animated, textured 3D caricature.")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"magicmirror.cli.{name}").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except MagicMirrorError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
