"""`magicmirror models fetch|check`: the third-party model files in the cache."""

from __future__ import annotations

from magicmirror.assets import ASSETS, fetch_all, model_path
from magicmirror.settings import get_settings


def _run(args) -> int:
    if args.action == "fetch":
        for path in fetch_all(get_settings().model_dir):
            print(f"ok {path}")
        return 0
    for name in ASSETS:
        print(f"ok {model_path(name, get_settings().model_dir)}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("models", help="fetch or check third-party model files")
    p.add_argument("action", choices=["fetch", "check"])
    p.set_defaults(func=_run)
