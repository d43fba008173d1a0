"""Shared benchmark helpers: a machine description and the results writer."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

RESULTS_DIR = Path(__file__).resolve().parent / "results"


def cpu_model() -> str:
    """CPU model name from /proc/cpuinfo, or platform.processor() where that file is absent."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine_info() -> str:
    """One line describing the machine: OS, logical CPU count, CPU model, Python version."""
    return (
        f"{platform.platform()}; {os.cpu_count()} logical CPUs; {cpu_model()}; "
        f"Python {platform.python_version()}"
    )


def write_result(name: str, data: dict) -> Path:
    """Write bench/results/<name>.json with data plus a "machine" line; returns the path."""
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / f"{name}.json"
    payload = {"machine": machine_info(), **data}
    path.write_text(json.dumps(payload, indent=2, sort_keys=False) + "\n")
    return path


def median_ms(fn: Callable[[], object], runs: int = 200, warmup: int = 10,
              clock: Callable[[], float] = time.perf_counter) -> float:
    """Median time of fn() in milliseconds over `runs` calls after `warmup` calls, by `clock`: wall
    time by default; time.thread_time gives what a call costs when other work shares the cores."""
    for _ in range(warmup):
        fn()
    times = np.empty(runs)
    for i in range(runs):
        t0 = clock()
        fn()
        times[i] = clock() - t0
    return float(np.median(times) * 1e3)
