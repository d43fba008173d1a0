"""Client-message validation and the vertex encodings of the live WebSocket."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from magicmirror.live.wire import (
    DOWNSCALE_LEVELS,
    DOWNSCALE_MARGIN,
    Limits,
    WireError,
    decode_vertices,
    downscale_level,
    encode_vertices,
    frame_geometry,
    image_format,
    parse_client_message,
)
from magicmirror.proto_gen import live_pb2 as pb

LIMITS = Limits(max_message_bytes=200_000, max_width=1280, max_height=1280)


def jpeg(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 80])
    assert ok
    return buf.tobytes()


def frame_message(image: bytes, width: int, height: int, seq: int = 7, **frame_size) -> bytes:
    frame = pb.LiveFrame(seq=seq, capture_ts_ms=123, image=image, width=width, height=height, **frame_size)
    return pb.ClientMessage(frame=frame).SerializeToString()


def code_of(data, limits=LIMITS) -> int:
    with pytest.raises(WireError) as info:
        parse_client_message(data, limits)
    return info.value.code


def test_valid_frame_round_trips(astronaut):
    data = jpeg(astronaut)
    msg = parse_client_message(frame_message(data, 512, 512), LIMITS)
    assert msg.frame.seq == 7 and msg.frame.image == data and image_format(data) == "jpeg"


def test_webp_is_recognised(astronaut):
    ok, buf = cv2.imencode(".webp", astronaut[:, :, ::-1])
    assert ok and image_format(buf.tobytes()) == "webp"


@pytest.mark.parametrize("payload", [b"\xff\xff\xff\xff", b"\x0a\x05ab", "text frame"])
def test_garbage_is_a_bad_message(payload):
    assert code_of(payload) == pb.Error.BAD_MESSAGE


def test_empty_message_names_the_missing_field():
    with pytest.raises(WireError, match="neither"):
        parse_client_message(b"", LIMITS)


def test_oversized_message_is_refused_before_parsing():
    assert code_of(b"\x00" * (LIMITS.max_message_bytes + 1)) == pb.Error.TOO_LARGE


def test_frame_dimensions_over_limit(astronaut):
    assert code_of(frame_message(jpeg(astronaut), 4000, 512)) == pb.Error.TOO_LARGE
    assert code_of(frame_message(jpeg(astronaut), 0, 0)) == pb.Error.BAD_MESSAGE


def test_a_reduced_image_names_its_camera_frame(astronaut):
    data = jpeg(astronaut)
    msg = parse_client_message(frame_message(data, 341, 256, frame_width=512, frame_height=384), LIMITS)
    assert frame_geometry(msg.frame) == (512, 384, pytest.approx(1.5, abs=0.01))
    assert frame_geometry(parse_client_message(frame_message(data, 512, 512), LIMITS).frame) == (512, 512, 1.0)
    for bad in ({"frame_width": 512}, {"frame_width": 200, "frame_height": 200},   # one side; enlarged
                {"frame_width": 1024, "frame_height": 512}):                     # two factors
        assert code_of(frame_message(data, 341, 341, **bad)) == pb.Error.BAD_MESSAGE, bad
    over = {"frame_width": 1200, "frame_height": 1200}                           # over the largest level
    assert code_of(frame_message(data, 256, 256, **over)) == pb.Error.BAD_MESSAGE
    assert code_of(frame_message(data, 512, 512, frame_width=4000, frame_height=4000)) == pb.Error.TOO_LARGE


def test_downscale_levels_keep_a_margin():
    assert downscale_level(1.0) == 1.0 and downscale_level(1.7) == 1.25
    assert downscale_level(2.36) == 2.0 and downscale_level(100.0) == DOWNSCALE_LEVELS[-1]
    assert all(downscale_level(m) <= DOWNSCALE_MARGIN * m or downscale_level(m) == 1.0
               for m in np.linspace(1.0, 6.0, 101))


def test_non_image_bytes_are_a_bad_image():
    err_code = code_of(frame_message(b"GIF89a" + b"\x00" * 50, 10, 10))
    assert err_code == pb.Error.BAD_IMAGE


@pytest.mark.parametrize("strength", [-0.5, 2.5, math.nan])
def test_strength_out_of_range(strength):
    data = pb.ClientMessage(control=pb.LiveControl(strength=strength)).SerializeToString()
    assert code_of(data) == pb.Error.BAD_MESSAGE


def test_unknown_mode_is_refused():
    control = pb.LiveControl()
    control.mode = 9  # proto3 enums keep unknown values
    data = pb.ClientMessage(control=control).SerializeToString()
    assert code_of(data) == pb.Error.BAD_MESSAGE


def test_shape_style_must_be_a_known_name():
    bad = pb.ClientMessage(control=pb.LiveControl(strength=1.0, shape_style="cubist")).SerializeToString()
    assert code_of(bad) == pb.Error.BAD_MESSAGE
    good = pb.ClientMessage(control=pb.LiveControl(strength=1.0, shape_style="big_head")).SerializeToString()
    assert parse_client_message(good, LIMITS).control.shape_style == "big_head"


def test_vertex_encodings_sizes_and_errors():
    rng = np.random.default_rng(0)
    v = (rng.normal(size=(468, 3)) * 6).astype(np.float32)  # a face-sized cloud, cm
    f32 = encode_vertices(v, pb.VERTEX_FLOAT32)
    f16 = encode_vertices(v, pb.VERTEX_FLOAT16)
    assert len(f32) == 468 * 12 and len(f16) == 468 * 6
    assert np.array_equal(decode_vertices(f32, pb.VERTEX_FLOAT32), v)  # bit-exact: float32 bytes copied as they are
    # half precision: 11-bit mantissa, so |error| <= |x| * 2^-11 (about 0.01 cm at 20 cm)
    err = np.abs(decode_vertices(f16, pb.VERTEX_FLOAT16) - v)
    assert np.all(err <= np.abs(v) * 2.0**-11 + 1e-7)
    with pytest.raises(ValueError):
        decode_vertices(f32[:-4], pb.VERTEX_FLOAT32)
