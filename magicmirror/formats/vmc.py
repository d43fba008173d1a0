"""VMC protocol out (OSC 1.0 over UDP): Apple's 52 ARKit weights and the head's rotation, per frame,
for VSeeFace, Warudo, VNyan and other VMC receivers (docs/vmc.md).

One OSC bundle a frame holds `/VMC/Ext/Blend/Val name value` for each of the 52 names, then
`/VMC/Ext/Blend/Apply`, then `/VMC/Ext/Bone/Pos Head px py pz qx qy qz qw`. The bone's rotation is
the head's rotation relative to a frontal face, in Unity's left-handed frame (+X right, +Y up,
+Z forward: z negated from our model frame, docs/conventions.md), so (qx, qy, qz, qw) =
(−x, −y, z, w) of ours; its position is left at 0 (receivers keep the rig's own neck length).
The encoder is a few byte joins over pre-encoded parts (bench/vmc.py: well under 0.2 ms a frame);
the UDP socket that sends them is the command line's (magicmirror.cli.vmc_out).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import APPLE_NAMES

DEFAULT_PORT = 39539
BLEND_VAL = "/VMC/Ext/Blend/Val"
BLEND_APPLY = "/VMC/Ext/Blend/Apply"
BONE_POS = "/VMC/Ext/Bone/Pos"
CV_TO_MODEL = np.diag([1.0, -1.0, -1.0])  # tracking's R (model -> OpenCV camera) -> head rotation


def osc_string(text: str) -> bytes:
    """OSC-string: ASCII, NUL-terminated, padded with NULs to a multiple of 4 bytes."""
    raw = text.encode("ascii") + b"\0"
    return raw + b"\0" * (-len(raw) % 4)


def osc_message(address: str, *args: str | float) -> bytes:
    """One OSC message with string ('s') and float32 ('f') arguments, big-endian."""
    tags = "," + "".join("s" if isinstance(a, str) else "f" for a in args)
    body = b"".join(osc_string(a) if isinstance(a, str) else struct.pack(">f", a) for a in args)
    return osc_string(address) + osc_string(tags) + body


def osc_bundle(messages: Sequence[bytes]) -> bytes:
    """An OSC bundle with time tag 1 ('immediately') holding `messages`."""
    return b"#bundle\0" + struct.pack(">Q", 1) + b"".join(struct.pack(">i", len(m)) + m for m in messages)


def head_quaternion(R: np.ndarray) -> np.ndarray:
    """(3, 3) tracking rotation (model -> OpenCV camera) -> (4,) x, y, z, w: the head's rotation
    from frontal in Unity's left-handed frame (Shepperd's method; scipy's is 20x slower a call)."""
    m = CV_TO_MODEL @ np.asarray(R, np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s
    x, y, z, w = q
    return np.array([-x, -y, z, w]) * (1.0 if w >= 0 else -1.0)


class VmcEncoder:
    """Frames (52 Apple weights, head rotation) -> one OSC bundle each: a pre-encoded bundle whose
    float slots are overwritten per frame (one numpy scatter, no per-message encoding)."""

    def __init__(self, names: Sequence[str] = APPLE_NAMES) -> None:
        self.names = tuple(names)
        zero = 0.0
        messages = [osc_message(BLEND_VAL, n, zero) for n in self.names] + [osc_message(BLEND_APPLY)]
        with_head = osc_bundle([*messages, osc_message(BONE_POS, "Head", *([zero] * 7))])
        self._without_head = osc_bundle(messages)
        self._template = np.frombuffer(with_head, np.uint8).copy()
        # byte offset of each Blend/Val float: the end of its message within the bundle
        ends = np.cumsum([4 + len(m) for m in messages[:-1]]) + 16
        self._weight_bytes = (ends - 4)[:, None] + np.arange(4)
        self._quat_bytes = len(with_head) - 16 + np.arange(16)

    def frame(self, weights: np.ndarray, R: np.ndarray | None) -> bytes:
        """weights (52,) in `names` order; R (3, 3) tracking rotation, or None to leave the head out."""
        values = np.asarray(weights, ">f4").view(np.uint8).reshape(-1, 4)
        out = self._template
        out[self._weight_bytes] = values
        if R is None:
            return out[: len(self._without_head)].tobytes()
        out[self._quat_bytes] = np.asarray(head_quaternion(R), ">f4").view(np.uint8)
        return out.tobytes()


def parse_target(text: str) -> tuple[str, int]:
    """'HOST:PORT' or 'HOST' (port 39539) -> (host, port); InputError when it is neither."""
    host, _, port = text.rpartition(":") if ":" in text else (text, "", str(DEFAULT_PORT))
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not host or not 0 < number < 65536:
        raise InputError(f"--vmc {text}: expected HOST:PORT (e.g. 127.0.0.1:{DEFAULT_PORT})")
    return host, number
