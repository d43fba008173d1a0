"""`make bench`: every benchmark, one process each (so thread settings and failures stay apart).

Each writes bench/results/<name>.json and prints its figures; this prints which ran and how long.
`python -m bench.run_all perception tracking` runs a subset.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time

BENCHMARKS = (
    "perception", "perception_accuracy", "landmarks_cli", "static_modeling", "texture", "tracking",
    "translation", "live", "burst", "soak", "browser",
)


def main(argv: list[str]) -> int:
    names = argv or list(BENCHMARKS)
    failed: list[str] = []
    for name in names:
        module = f"bench.{name}"
        if importlib.util.find_spec(module) is None:
            print(f"== {name}: no such benchmark", flush=True)
            failed.append(name)
            continue
        print(f"== {name}", flush=True)
        t0 = time.monotonic()
        rc = subprocess.call([sys.executable, "-m", module])
        print(f"== {name}: {'ok' if rc == 0 else f'FAILED (exit {rc})'} in {time.monotonic() - t0:.0f} s",
              flush=True)
        if rc:
            failed.append(name)
    if failed:
        print(f"failed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
