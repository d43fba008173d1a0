"""A saved sample of each binary live message decodes to the values it was written with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from magicmirror.live.wire import Limits, decode_vertices, parse_client_message
from magicmirror.media.images import decode_image
from magicmirror.proto_gen import live_pb2 as pb

SAMPLES = Path(__file__).resolve().parent / "samples"


def load(name: str) -> bytes:
    return (SAMPLES / name).read_bytes()


def test_client_frame_sample_passes_validation_and_decodes():
    msg = parse_client_message(load("client_frame.bin"), Limits())
    f = msg.frame
    assert (f.session_id, f.seq, f.capture_ts_ms, f.width, f.height) == ("s1", 42, 1_765_000_000_000, 16, 16)
    assert decode_image(f.image).shape == (16, 16, 3)


def test_client_control_sample():
    msg = parse_client_message(load("client_control.bin"), Limits())
    assert msg.control.strength == pytest.approx(1.5) and msg.control.mode == pb.MODE_CARICATURE


def test_server_samples():
    start = pb.ServerMessage.FromString(load("server_start.bin"))
    assert start.WhichOneof("msg") == "start"
    assert list(start.start.blendshape_names) == ["jawOpen", "eyeBlink_L"] and start.start.n_vertices == 4
    result = pb.ServerMessage.FromString(load("server_result.bin")).result
    assert result.seq == 42 and result.dropped == 3 and len(result.rotation) == 9
    v = decode_vertices(result.vertices, result.vertex_encoding)
    assert np.array_equal(v, np.arange(12, dtype=np.float32).reshape(4, 3))  # bit-exact: small integers in float32
    assert result.timings.total_ms == pytest.approx(9)
    end = pb.ServerMessage.FromString(load("server_end.bin")).end
    assert (end.reason, end.frames_received, end.results_sent, end.dropped) == ("client closed", 100, 97, 3)
    error = pb.ServerMessage.FromString(load("server_error.bin")).error
    assert error.code == pb.Error.TOO_LARGE and error.seq == 42 and not error.fatal


def test_bus_samples():
    entry = pb.BusInput.FromString(load("bus_input.bin"))
    assert entry.index == 5 and entry.message.frame.seq == 42
    tracked = pb.BusTracked.FromString(load("bus_tracked.bin"))
    assert tracked.result.seq == 42 and tracked.mode == pb.MODE_CARICATURE
