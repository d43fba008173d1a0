"""Hostile input: whatever bytes arrive, the validator answers a ClientMessage or a WireError."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from magicmirror.live.wire import Limits, WireError, parse_client_message
from magicmirror.proto_gen import live_pb2 as pb
from magicmirror.translation.smoothing import MAX_STRENGTH

LIMITS = Limits(max_message_bytes=4096, max_width=640, max_height=480)
CODES = set(pb.Error.Code.values())


def check(data) -> None:
    try:
        msg = parse_client_message(data, LIMITS)
    except WireError as exc:
        assert exc.code in CODES and str(exc)
        return
    kind = msg.WhichOneof("msg")
    assert kind in ("frame", "control")
    if kind == "frame":
        assert 0 < msg.frame.width <= 640 and 0 < msg.frame.height <= 480 and msg.frame.image
    else:
        assert 0 <= msg.control.strength <= MAX_STRENGTH


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=6000))
def test_random_bytes(data):
    check(data)


@settings(max_examples=300, deadline=None)
@given(st.builds(pb.LiveFrame, seq=st.integers(0, 2**32 - 1), width=st.integers(0, 5000),
                 height=st.integers(0, 5000),
                 image=st.one_of(st.binary(max_size=64),
                                 st.binary(max_size=64).map(lambda b: b"\xff\xd8\xff" + b))),
       st.integers(0, 40))
def test_mutated_frames(frame, cut):
    data = pb.ClientMessage(frame=frame).SerializeToString()
    check(data)
    check(data[: max(0, len(data) - cut)])  # truncated messages too


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True, width=32), st.integers(0, 10))
def test_controls(strength, mode):
    control = pb.LiveControl(strength=strength)
    control.mode = mode
    check(pb.ClientMessage(control=control).SerializeToString())


@given(st.text(max_size=200))
def test_text_messages(text):
    check(text)
