"""Run the Khronos glTF validator (tools/gltf-validate, npm `gltf-validator`) on a file."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

TOOL = Path(__file__).resolve().parents[2] / "tools" / "gltf-validate" / "validate.js"


def validator_available() -> bool:
    """True when node and the installed validator (npm ci in tools/gltf-validate) are present."""
    return shutil.which("node") is not None and (TOOL.parent / "node_modules" / "gltf-validator").is_dir()


def validate_gltf(path: Path, timeout: float = 60.0) -> dict:
    """The validator's JSON report for a .glb/.gltf (report["issues"]["numErrors"] etc.)."""
    proc = subprocess.run(["node", str(TOOL), str(path)], capture_output=True, text=True, timeout=timeout)
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"gltf validator failed on {path}: {proc.stderr.strip()}")
    return json.loads(proc.stdout)
