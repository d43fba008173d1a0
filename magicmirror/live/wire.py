"""The live path's binary messages: parse what clients send (with limits), build what they get.

Every message is one of proto/magicmirror/v1/live.proto's (generated into
magicmirror.proto_gen.live_pb2). Vertices travel as raw little-endian float32 or float16
bytes, n x 3 row-major, centimetres, model frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from google.protobuf.message import DecodeError

from magicmirror.proto_gen import live_pb2 as pb
from magicmirror.translation.smoothing import MAX_STRENGTH
from magicmirror.translation.styles import style_names

ErrorCode = pb.Error.Code

# Magic bytes of the image formats a frame may carry (browsers encode JPEG or WebP).
_JPEG = b"\xff\xd8\xff"
_WEBP_RIFF, _WEBP_TAG = b"RIFF", b"WEBP"


# The factors a client may send a frame reduced by (LiveResult.max_downscale): a few fixed steps,
# so a browser resizes its capture canvas only when the face's size crosses one.
DOWNSCALE_LEVELS = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0)
# The share of the largest lossless factor a result offers: the face may come nearer before the
# next frame (over 22 fixture videos that factor shrank by at most 10 % from one frame to the
# next, 7 % at the 99.9th percentile).
DOWNSCALE_MARGIN = 0.85


def downscale_level(max_scale: float) -> float:
    """The largest of DOWNSCALE_LEVELS within DOWNSCALE_MARGIN of max_scale (1.0 at least)."""
    fitting = [s for s in DOWNSCALE_LEVELS if s <= DOWNSCALE_MARGIN * max_scale]
    return fitting[-1] if fitting else 1.0


def frame_geometry(frame: pb.LiveFrame) -> tuple[int, int, float]:
    """(camera frame width, height in px, how many frame px one image px spans) of a checked frame."""
    if not frame.frame_width:
        return frame.width, frame.height, 1.0
    return frame.frame_width, frame.frame_height, frame.frame_width / frame.width


@dataclass(frozen=True)
class Limits:
    """What one live session accepts: bytes per WebSocket message and frame size in pixels."""

    max_message_bytes: int = 1_000_000
    max_width: int = 1920
    max_height: int = 1920


class WireError(Exception):
    """A client message the gateway refuses; `code` is an Error.Code, the text says what to fix."""

    def __init__(self, code: int, message: str, seq: int = 0) -> None:
        super().__init__(message)
        self.code = code
        self.seq = seq


def image_format(data: bytes) -> str | None:
    """'jpeg', 'webp' or None, from the first bytes."""
    if data.startswith(_JPEG):
        return "jpeg"
    if len(data) >= 12 and data[:4] == _WEBP_RIFF and data[8:12] == _WEBP_TAG:
        return "webp"
    return None


def parse_client_message(data: bytes | str, limits: Limits) -> pb.ClientMessage:
    """One WebSocket message -> a validated ClientMessage, or WireError saying what is wrong.

    Checks: binary, size, protobuf syntax, one of frame/control set, frame dimensions within
    limits, image bytes that look like JPEG or WebP, strength in range. Pixels are decoded
    later by the service that owns the session (the gateway stays cheap).
    """
    if isinstance(data, str):
        raise WireError(ErrorCode.BAD_MESSAGE, "send binary ClientMessage protobufs, not text")
    if len(data) > limits.max_message_bytes:
        raise WireError(ErrorCode.TOO_LARGE, f"message of {len(data):,} bytes is over the limit of "
                        f"{limits.max_message_bytes:,}; send smaller JPEG/WebP frames")
    msg = pb.ClientMessage()
    try:
        msg.ParseFromString(data)
    except DecodeError as exc:
        raise WireError(ErrorCode.BAD_MESSAGE, f"not a ClientMessage protobuf ({exc})") from None
    kind = msg.WhichOneof("msg")
    if kind == "frame":
        _check_frame(msg.frame, limits)
    elif kind == "control":
        _check_control(msg.control, limits)
    else:
        raise WireError(ErrorCode.BAD_MESSAGE, "ClientMessage has neither `frame` nor `control` set")
    return msg


def _check_frame(frame: pb.LiveFrame, limits: Limits) -> None:
    seq = frame.seq
    if not frame.image:
        raise WireError(ErrorCode.BAD_IMAGE, "frame has no image bytes", seq)
    if image_format(frame.image) is None:
        raise WireError(ErrorCode.BAD_IMAGE, "frame image is neither JPEG nor WebP", seq)
    if not (0 < frame.width <= limits.max_width and 0 < frame.height <= limits.max_height):
        raise WireError(ErrorCode.TOO_LARGE if frame.width and frame.height else ErrorCode.BAD_MESSAGE,
                        f"frame size {frame.width}x{frame.height} must be within 1..{limits.max_width}"
                        f" x 1..{limits.max_height}", seq)
    if frame.frame_width or frame.frame_height:
        _check_downscaled(frame, limits)


def _check_downscaled(frame: pb.LiveFrame, limits: Limits) -> None:
    """A reduced image of a larger camera frame: both sizes set, within limits, one factor for
    both sides (to a pixel of rounding) and at most the largest of DOWNSCALE_LEVELS."""
    fw, fh, seq = frame.frame_width, frame.frame_height, frame.seq
    if not (fw <= limits.max_width and fh <= limits.max_height):
        raise WireError(ErrorCode.TOO_LARGE, f"camera frame {fw}x{fh} must be within "
                        f"{limits.max_width}x{limits.max_height}", seq)
    scale = fw / frame.width
    top = DOWNSCALE_LEVELS[-1]
    if not (fw >= frame.width and fh >= frame.height and scale <= top + 1e-6
            and abs(fh / scale - frame.height) <= 1.0):
        raise WireError(ErrorCode.BAD_MESSAGE,
                        f"a {frame.width}x{frame.height} image cannot be camera frame {fw}x{fh} reduced "
                        f"by one factor of 1..{top:g} (set frame_width and frame_height both, or neither)", seq)


def _check_control(control: pb.LiveControl, limits: Limits) -> None:
    if not (0.0 <= control.strength <= MAX_STRENGTH):  # also refuses NaN
        raise WireError(ErrorCode.BAD_MESSAGE,
                        f"strength {control.strength} must be within 0..{MAX_STRENGTH:g}")
    if control.mode not in pb.Mode.values():
        raise WireError(ErrorCode.BAD_MESSAGE, f"unknown mode {control.mode}")
    if control.shape_style and control.shape_style not in style_names():
        raise WireError(ErrorCode.BAD_MESSAGE,
                        f"shape style {control.shape_style[:40]!r} must be one of {', '.join(style_names())}")


def encode_vertices(vertices: np.ndarray, encoding: int) -> bytes:
    """(n, 3) float vertices -> little-endian float32 or float16 bytes (VertexEncoding value)."""
    dtype = "<f2" if encoding == pb.VERTEX_FLOAT16 else "<f4"
    return np.ascontiguousarray(vertices, dtype=dtype).tobytes()


def decode_vertices(data: bytes, encoding: int) -> np.ndarray:
    """Bytes from encode_vertices -> (n, 3) float32."""
    dtype = "<f2" if encoding == pb.VERTEX_FLOAT16 else "<f4"
    flat = np.frombuffer(data, dtype=dtype)
    if flat.size % 3:
        raise ValueError(f"{flat.size} values is not a whole number of (x, y, z) vertices")
    return flat.reshape(-1, 3).astype(np.float32)


def error_message(code: int, text: str, seq: int = 0, fatal: bool = False) -> bytes:
    """A serialized ServerMessage carrying an Error."""
    return pb.ServerMessage(error=pb.Error(code=code, message=text, seq=seq, fatal=fatal)).SerializeToString()


def end_message(reason: str, frames_received: int, results_sent: int, dropped: int) -> bytes:
    """A serialized ServerMessage carrying a SessionEnd."""
    return pb.ServerMessage(end=pb.SessionEnd(reason=reason, frames_received=frames_received,
                                              results_sent=results_sent, dropped=dropped)).SerializeToString()
