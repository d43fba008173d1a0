"""Every decoder of user bytes, fed random and mutated input: it returns a well-formed result or
raises InputError, never another exception, within a deadline and without large allocations.

Decoders: magicmirror.media.images.decode_image / is_image (uploaded photos),
magicmirror.media.video.open_video / iter_frames (uploaded videos), and the live path's frame
decoder magicmirror.live.steps.decode_frame (the JPEG/WebP inside a LiveFrame, after
magicmirror.live.wire has validated the message; tests/unit/live/test_wire_fuzz.py fuzzes that).
"""

from __future__ import annotations

import io
import struct

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from magicmirror.errors import InputError
from magicmirror.live.steps import decode_frame
from magicmirror.live.wire import Limits, WireError, parse_client_message
from magicmirror.media.images import decode_image, is_image
from magicmirror.media.video import iter_frames, open_video
from magicmirror.proto_gen import live_pb2 as pb

MAX_PIXELS = 2_000_000
FUZZ = settings(max_examples=150, deadline=5000,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _encoded(fmt: str, size: int = 96, **save) -> bytes:
    rng = np.random.default_rng(7)
    image = (rng.random((size, size + 16, 3)) * 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format=fmt, **save)
    return buf.getvalue()


SEEDS = {fmt: _encoded(fmt) for fmt in ("JPEG", "PNG", "WEBP", "BMP", "GIF", "TIFF")}
SEEDS["PJPEG"] = _encoded("JPEG", progressive=True)


@st.composite
def mutated(draw, seeds: dict[str, bytes]) -> bytes:
    """A real encoded file, then some of: truncation, byte flips, inserted or deleted runs,
    and forged 16/32-bit size fields (what a decompression bomb changes)."""
    data = bytearray(seeds[draw(st.sampled_from(sorted(seeds)))])
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["cut", "flip", "insert", "delete", "size16", "size32"]))
        if not data:
            break
        at = draw(st.integers(0, len(data) - 1))
        if op == "cut":
            del data[at:]
        elif op == "flip":
            data[at] = draw(st.integers(0, 255))
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=64))
        elif op == "delete":
            del data[at:at + draw(st.integers(1, 64))]
        elif op == "size16" and at + 2 <= len(data):
            data[at:at + 2] = struct.pack(">H", draw(st.sampled_from([0, 1, 0x7FFF, 0xFFFF])))
        elif op == "size32" and at + 4 <= len(data):
            data[at:at + 4] = struct.pack(">I", draw(st.sampled_from([0, 1, 65535, 2**31 - 1])))
    return bytes(data)


def check_image(data: bytes) -> None:
    try:
        rgb = decode_image(data, max_pixels=MAX_PIXELS, name="photo 1")
    except InputError as exc:
        assert str(exc).startswith("photo 1: ")
        return
    assert rgb.dtype == np.uint8 and rgb.ndim == 3 and rgb.shape[2] == 3
    assert 0 < rgb.shape[0] * rgb.shape[1] <= MAX_PIXELS


@FUZZ
@given(data=st.binary(max_size=4096))
def test_decode_image_random_bytes(data, bounded_memory):
    check_image(data)
    assert is_image(data) in (True, False)


@FUZZ
@given(data=mutated(SEEDS))
def test_decode_image_mutated_real_files(data, bounded_memory):
    check_image(data)


@pytest.mark.parametrize("fmt", sorted(SEEDS))
def test_every_truncation_of_a_real_header(fmt, bounded_memory):
    data = SEEDS[fmt]
    for cut in range(0, min(len(data), 400)):
        check_image(data[:cut])
    for cut in range(400, len(data), max(1, len(data) // 50)):
        check_image(data[:cut])


LIVE_SEEDS = {"JPEG": SEEDS["JPEG"], "PJPEG": SEEDS["PJPEG"], "WEBP": SEEDS["WEBP"]}


@FUZZ
@given(image=mutated(LIVE_SEEDS), width=st.integers(1, 200), height=st.integers(1, 200))
def test_live_frame_decoder(image, width, height, bounded_memory):
    """The tracking service's decode of a frame the gateway let through: InputError or an image
    of exactly the declared size."""
    frame = pb.LiveFrame(seq=3, image=image, width=width, height=height)
    try:
        parse_client_message(pb.ClientMessage(frame=frame).SerializeToString(), Limits())
    except WireError:
        return  # the gateway refuses it; the service never sees it
    try:
        rgb = decode_frame(frame, max_pixels=MAX_PIXELS)
    except InputError as exc:
        assert str(exc).startswith("frame 3: ")
        return
    assert rgb.shape == (height, width, 3) and rgb.dtype == np.uint8


def test_live_frame_whose_header_claims_a_huge_image(bounded_memory):
    """A JPEG whose SOF says 65500 x 65500 inside a frame declaring 96 x 112: refused by size,
    before any pixel buffer is allocated."""
    data = bytearray(SEEDS["JPEG"])
    sof = data.index(b"\xff\xc0")
    data[sof + 5:sof + 9] = struct.pack(">HH", 65500, 65500)
    frame = pb.LiveFrame(seq=1, image=bytes(data), width=112, height=96)
    with pytest.raises(InputError, match="frame 1: "):
        decode_frame(frame, max_pixels=MAX_PIXELS)


@pytest.fixture(scope="module")
def small_mp4(tmp_path_factory) -> bytes:
    path = tmp_path_factory.mktemp("video") / "clip.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (64, 48))
    for i in range(12):
        writer.write(np.full((48, 64, 3), (i * 20) % 255, np.uint8))
    writer.release()
    return path.read_bytes()


@settings(max_examples=60, deadline=10_000,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_video_decoding_of_mutated_files(small_mp4, tmp_path, data, bounded_memory):
    blob = data.draw(st.one_of(mutated({"MP4": small_mp4}), st.binary(max_size=2048)))
    path = tmp_path / "upload.mp4"
    path.write_bytes(blob)
    try:
        info = open_video(path)
    except InputError as exc:
        assert str(path) in str(exc)
        return
    assert info.width > 0 and info.height > 0 and info.frame_count >= 0 and np.isfinite(info.fps)
    count = 0
    for index, t, rgb in iter_frames(path):
        assert rgb.ndim == 3 and rgb.shape[2] == 3 and np.isfinite(t) and index == count
        count += 1
        assert count <= 10_000, "a 12-frame file decoded into endless frames"
