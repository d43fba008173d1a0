"""Writes one saved sample of each binary live message (run once; the samples are committed).

`python tests/unit/live/samples/make_samples.py` — test_samples.py decodes them, so a schema
change that breaks old clients or stored frames fails a test instead of a browser.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from magicmirror.proto_gen import live_pb2 as pb

HERE = Path(__file__).resolve().parent


def tiny_jpeg() -> bytes:
    """A 16x16 synthetic gradient (no third-party pixels)."""
    y, x = np.mgrid[0:16, 0:16]
    bgr = np.stack([x * 16, y * 16, (x + y) * 8], axis=-1).astype(np.uint8)
    return cv2.imencode(".jpg", bgr)[1].tobytes()


def samples() -> dict[str, bytes]:
    frame = pb.LiveFrame(session_id="s1", seq=42, capture_ts_ms=1_765_000_000_000, image=tiny_jpeg(),
                         width=16, height=16)
    client_frame = pb.ClientMessage(frame=frame)
    client_control = pb.ClientMessage(control=pb.LiveControl(strength=1.5, mode=pb.MODE_CARICATURE))
    vertices = np.arange(12, dtype="<f2").reshape(4, 3)
    result = pb.LiveResult(seq=42, rotation=[1, 0, 0, 0, -1, 0, 0, 0, -1], translation=[0, 0, 50],
                           weights=[0.25, 0.5], vertices=vertices.tobytes(),
                           vertex_encoding=pb.VERTEX_FLOAT16, dropped=3,
                           capture_ts_ms=1_765_000_000_000, mode=pb.MODE_CARICATURE, strength=1.5,
                           timings=pb.Timings(decode_ms=1.5, track_ms=4, translate_ms=1, total_ms=9))
    return {
        "client_frame.bin": client_frame.SerializeToString(),
        "client_control.bin": client_control.SerializeToString(),
        "server_start.bin": pb.ServerMessage(start=pb.SessionStart(
            session_id="s1", avatar_id="a1", blendshape_names=["jawOpen", "eyeBlink_L"], n_vertices=4,
            vertex_encoding=pb.VERTEX_FLOAT16, max_message_bytes=1_000_000, max_width=1920,
            max_height=1920)).SerializeToString(),
        "server_result.bin": pb.ServerMessage(result=result).SerializeToString(),
        "server_end.bin": pb.ServerMessage(end=pb.SessionEnd(
            reason="client closed", frames_received=100, results_sent=97, dropped=3)).SerializeToString(),
        "server_error.bin": pb.ServerMessage(error=pb.Error(
            code=pb.Error.TOO_LARGE, message="too big", seq=42, fatal=False)).SerializeToString(),
        "bus_input.bin": pb.BusInput(index=5, received_ts_ms=1_765_000_000_001.5,
                                     message=client_frame).SerializeToString(),
        "bus_tracked.bin": pb.BusTracked(result=result, received_ts_ms=1_765_000_000_001.5,
                                         mode=pb.MODE_CARICATURE, strength=1.5).SerializeToString(),
    }


if __name__ == "__main__":
    for name, data in samples().items():
        (HERE / name).write_bytes(data)
        print(f"wrote {name} ({len(data)} bytes)")
