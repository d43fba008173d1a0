"""The committed generated protobuf code matches what proto/ compiles to (else: `make proto`)."""

from __future__ import annotations

import pytest

from magicmirror import protogen


def test_generated_code_is_current(tmp_path):
    pytest.importorskip("grpc_tools", reason="grpcio-tools (a dev dependency) is not installed")
    for fresh in protogen.generate(tmp_path):
        committed = protogen.OUT_DIR / fresh.name
        assert committed.is_file(), f"{committed} is missing: run `make proto`"
        assert committed.read_bytes() == fresh.read_bytes(), f"{committed.name} is stale: run `make proto`"
