"""Generate the Python protobuf modules from proto/ into magicmirror/proto_gen/.

`make proto` (python -m magicmirror.protogen) rewrites them; the generated files are
committed so that a plain install needs no compiler, and tests/unit/live/test_proto_current.py
regenerates into a temporary folder and fails when the committed copy differs. Needs
grpcio-tools (a dev dependency).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PROTO_ROOT = REPO / "proto"
OUT_DIR = Path(__file__).resolve().parent / "proto_gen"
# proto file (relative to proto/) -> generated module name in proto_gen/
SOURCES = {"magicmirror/v1/live.proto": "live_pb2"}


def generate(out_dir: Path) -> list[Path]:
    """Compile every proto in SOURCES; write <module>.py and <module>.pyi flat into out_dir."""
    from grpc_tools import protoc

    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        for source, module in SOURCES.items():
            rc = protoc.main(["protoc", f"-I{PROTO_ROOT}", f"--python_out={tmp}",
                              f"--pyi_out={tmp}", str(PROTO_ROOT / source)])
            if rc != 0:
                raise RuntimeError(f"protoc failed on {source} (exit {rc})")
            stem = Path(tmp) / source.removesuffix(".proto")
            for suffix in (".py", ".pyi"):
                target = out_dir / f"{module}{suffix}"
                target.write_bytes(Path(f"{stem}_pb2{suffix}").read_bytes())
                written.append(target)
    return written


def main() -> int:
    for path in generate(OUT_DIR):
        print(f"wrote {path.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
