"""VMC output cost per frame: encoding one bundle (52 Blend/Val, Apply, Head bone) and sending it
over UDP to a local socket, on one thread.

`python -m bench.vmc` prints the figures and writes bench/results/vmc.json: medians and 99th
percentiles over 5,000 frames of varied weights and head rotations; the target is ≤ 0.2 ms a frame.
"""

from __future__ import annotations

import os
import socket
import time

import numpy as np
from scipy.spatial.transform import Rotation

from bench.common import write_result
from magicmirror.cli.vmc_out import VmcSender
from magicmirror.formats.vmc import VmcEncoder

FRAMES = 5000
TARGET_MS = 0.2


def _times_ms(fn, weights: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    out = np.empty(len(weights))
    for i in range(len(weights)):
        t0 = time.perf_counter()
        fn(weights[i], rotations[i])
        out[i] = time.perf_counter() - t0
    return out * 1e3


def main() -> None:
    rng = np.random.default_rng(0)
    weights = rng.uniform(0, 1, (FRAMES, 52))
    rotations = np.diag([1.0, -1.0, -1.0]) @ Rotation.from_euler(
        "yxz", rng.uniform(-30, 30, (FRAMES, 3)), degrees=True).as_matrix()
    encoder = VmcEncoder()
    _times_ms(encoder.frame, weights[:200], rotations[:200])  # warm-up
    encode = _times_ms(encoder.frame, weights, rotations)
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    with VmcSender("127.0.0.1", receiver.getsockname()[1]) as sender:
        _times_ms(sender.send, weights[:200], rotations[:200])
        send = _times_ms(sender.send, weights, rotations)
    receiver.close()
    figures = {
        "frames": FRAMES, "bundle_bytes": len(encoder.frame(weights[0], rotations[0])),
        "encode_ms_median": round(float(np.median(encode)), 4),
        "encode_ms_p99": round(float(np.percentile(encode, 99)), 4),
        "encode_and_send_ms_median": round(float(np.median(send)), 4),
        "encode_and_send_ms_p99": round(float(np.percentile(send, 99)), 4),
        "target_ms": TARGET_MS, "met": bool(np.median(send) <= TARGET_MS),
        "load_average_1min": round(os.getloadavg()[0], 2), "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    for key, value in figures.items():
        print(f"{key}: {value}")
    print(f"-> {write_result('vmc', figures)}")


if __name__ == "__main__":
    main()
