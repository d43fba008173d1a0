"""`magicmirror serve [--port P] [--data-dir DIR] [--workers N]`: the whole system on this machine
(embedded Redis unless REDIS_URL, gateway, workers, live services), as `make run` starts it."""

from __future__ import annotations

import argparse
import os


def run(args: argparse.Namespace) -> int:
    # The launcher and its children read their settings from the environment.
    for name, value in (("MM_PORT", args.port), ("MM_DATA_DIR", args.data_dir), ("MM_WORKERS", args.workers)):
        if value is not None:
            os.environ[name] = str(value)
    from services.launcher import main

    return main()


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", help="start Redis (embedded), the gateway, workers and live services")
    p.add_argument("--port", type=int, help="gateway port (MM_PORT, default 8000)")
    p.add_argument("--data-dir", help="data folder (MM_DATA_DIR)")
    p.add_argument("--workers", type=int, help="static-modeling workers (MM_WORKERS, default 1)")
    p.set_defaults(func=run)
