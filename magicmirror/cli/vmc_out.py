"""The command line's VMC output: a UDP socket sending formats.vmc bundles, and a take's replay
at its own timing (`magicmirror live --vmc`, `magicmirror track TAKE --vmc`)."""

from __future__ import annotations

import socket
import time

import numpy as np

from magicmirror.errors import InputError
from magicmirror.formats.vmc import DEFAULT_PORT, VmcEncoder


class VmcSender:
    """A UDP socket sending VmcEncoder bundles to (host, port); a context manager."""

    def __init__(self, host: str, port: int = DEFAULT_PORT) -> None:
        try:
            info = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
        except socket.gaierror as exc:
            raise InputError(f"--vmc {host}:{port}: unknown host ({exc})") from None
        self.address = info[4]
        self.socket = socket.socket(info[0], socket.SOCK_DGRAM)
        self.encoder = VmcEncoder()
        self.frames = 0

    def send(self, weights: np.ndarray, R: np.ndarray | None) -> None:
        """One frame: weights (52,) Apple order, R (3, 3) or None."""
        try:
            self.socket.sendto(self.encoder.frame(weights, R), self.address)
        except OSError:  # a receiver not (yet) listening: UDP drops the frame, as it would anyway
            return
        self.frames += 1

    def close(self) -> None:
        self.socket.close()

    def __enter__(self) -> VmcSender:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def replay(take, sender: VmcSender, clock=time.monotonic, sleep=time.sleep) -> int:
    """Send a formats.take.Take at its own timing (lost frames hold the last values); the frames sent."""
    start = clock()
    for i in range(take.n_frames):
        delay = start + float(take.times[i] - take.times[0]) - clock()
        if delay > 0:
            sleep(delay)
        sender.send(take.weights[i], take.rotations[i] if take.has_pose else None)
    return sender.frames
