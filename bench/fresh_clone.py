"""`make run` from a fresh clone: seconds until the gateway answers /healthz, and the venv's size.

Clones the repository's committed HEAD into a temporary folder, runs `make run` there (CI=true, its
own port and data folder), polls /healthz, fetches the page, stops the process group and measures
the venv as `du` does (allocated blocks). pip's, npm's and the model files' caches are the
machine's own: the first run on a new machine also downloads. Not part of `bench.run_all` (it
builds a second venv).

    python -m bench.fresh_clone [--keep DIR] [--rev COMMIT] → bench/results/fresh_clone.json
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from bench.common import write_result

REPO = Path(__file__).resolve().parents[1]
SERVING_EXCLUDED = ("torch", "numba", "llvmlite", "pytest", "skimage")


def disk_mb(path: Path) -> float:
    """Allocated size of a tree in MiB (st_blocks, as `du -s`), links not followed."""
    total = 0
    for root, dirs, files in os.walk(path):
        for name in dirs + files:
            total += os.lstat(os.path.join(root, name)).st_blocks * 512
    return total / 2**20


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def measure(clone: Path, timeout_s: float, rev: str | None = None) -> dict:
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True)
    if rev:
        subprocess.run(["git", "-C", str(clone), "checkout", "--quiet", rev], check=True)
    port = free_port()
    env = {**os.environ, "CI": "true", "MM_PORT": str(port), "MM_DATA_DIR": str(clone / "data")}
    env.pop("VIRTUAL_ENV", None)  # the clone's make makes its own venv from the base interpreter
    if sys.prefix != sys.base_prefix:
        here = os.path.dirname(sys.executable)
        env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if p != here)
    load_before = os.getloadavg()
    start = time.perf_counter()
    with open(clone / "make-run.log", "w") as log:
        proc = subprocess.Popen(["make", "run"], cwd=clone, env=env, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
    healthy_s, page_status = None, None
    try:
        while time.perf_counter() - start < timeout_s and proc.poll() is None:
            try:
                if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=2).status_code == 200:
                    healthy_s = time.perf_counter() - start
                    page_status = httpx.get(f"http://127.0.0.1:{port}/", timeout=10).status_code
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.5)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    site = next((clone / ".venv" / "lib").glob("python3*/site-packages"))
    packages = sorted(((disk_mb(p), p.name) for p in site.iterdir() if p.is_dir()), reverse=True)
    return {
        "healthz_after_s": None if healthy_s is None else round(healthy_s, 1),
        "page_status": page_status,
        "venv_mb": round(disk_mb(clone / ".venv")),
        "excluded_present": [name for name in SERVING_EXCLUDED if (site / name).exists()],
        "largest_mb": {name: round(mb) for mb, name in packages[:8]},
        "load_avg_before": [round(x, 2) for x in load_before],
        "load_avg_after": [round(x, 2) for x in os.getloadavg()],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", type=Path, help="clone here and keep it (default: a temporary folder, removed)")
    parser.add_argument("--rev", help="check out this commit in the clone (default: HEAD), e.g. to compare")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds to wait for /healthz")
    args = parser.parse_args(argv)
    parent = args.keep.parent if args.keep else Path(tempfile.mkdtemp(prefix="mm-fresh-"))
    clone = args.keep or parent / "magicmirror"
    try:
        result = {"rev": args.rev or "HEAD", **measure(clone, args.timeout, args.rev)}
    finally:
        if not args.keep:
            shutil.rmtree(parent, ignore_errors=True)
    print(f"make run from a fresh clone: /healthz after {result['healthz_after_s']} s, page {result['page_status']}, "
          f"venv {result['venv_mb']} MB (excluded packages present: {result['excluded_present'] or 'none'}), "
          f"load {result['load_avg_before']} -> {result['load_avg_after']}")
    print("largest:", ", ".join(f"{name} {mb} MB" for name, mb in result["largest_mb"].items()))
    if not args.rev:
        write_result("fresh_clone", result)
    return 0 if result["healthz_after_s"] is not None and not result["excluded_present"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
