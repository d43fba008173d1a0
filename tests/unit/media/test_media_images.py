"""decode_image / read_image: the bad-input matrix and the conversions to (h, w, 3) uint8 RGB."""

from __future__ import annotations

import io
import struct
import zlib

import cv2
import numpy as np
import pytest
from PIL import Image

from magicmirror.errors import InputError
from magicmirror.media import decode_image, media_kind, read_image


def _png(array: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", array)
    assert ok
    return buf.tobytes()


def _png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims width × height but carries one tiny IDAT (a decompression bomb)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def test_rgb_png_round_trips_exactly():
    rgb = np.random.default_rng(0).integers(0, 256, (17, 23, 3), dtype=np.uint8)
    out = decode_image(_png(rgb[:, :, ::-1]))
    assert out.dtype == np.uint8 and out.shape == (17, 23, 3)
    np.testing.assert_array_equal(out, rgb)


def test_not_an_image():
    with pytest.raises(InputError, match="not an image"):
        decode_image(b"hello, this is text and not a picture" * 10, name="notes.txt")


def test_empty_file_is_zero_size():
    with pytest.raises(InputError, match="empty"):
        decode_image(b"", name="empty.png")


@pytest.mark.parametrize("fmt", [".png", ".jpg"])
def test_truncated(fmt):
    rgb = np.random.default_rng(1).integers(0, 256, (200, 200, 3), dtype=np.uint8)
    ok, buf = cv2.imencode(fmt, rgb)
    data = buf.tobytes()
    with pytest.raises(InputError, match="truncated|corrupt|cannot read"):
        decode_image(data[: len(data) // 2], name=f"cut{fmt}")


def test_decompression_bomb_refused_from_the_header():
    bomb = _png_header_only(60_000, 60_000)
    with pytest.raises(InputError, match="over the limit"):
        decode_image(bomb, max_pixels=40_000_000, name="bomb.png")


def test_pixel_limit_is_the_callers():
    data = _png(np.zeros((100, 100, 3), np.uint8))
    assert decode_image(data, max_pixels=10_000).shape == (100, 100, 3)
    with pytest.raises(InputError, match="10,000 pixels is over the limit of 9,999"):
        decode_image(data, max_pixels=9_999)


def test_one_channel_becomes_grey_rgb():
    grey = np.arange(64, dtype=np.uint8).reshape(8, 8) * 3
    out = decode_image(_png(grey))
    assert out.shape == (8, 8, 3)
    for c in range(3):
        np.testing.assert_array_equal(out[:, :, c], grey)


def test_sixteen_bit_grey_and_colour_scale_to_eight_bits():
    grey16 = np.full((4, 5), 40_000, np.uint16)
    assert decode_image(_png(grey16))[0, 0].tolist() == [round(40_000 * 255 / 65535)] * 3
    bgr16 = np.zeros((4, 5, 3), np.uint16)
    bgr16[..., 0], bgr16[..., 1], bgr16[..., 2] = 65535, 30_000, 1_000
    assert decode_image(_png(bgr16))[0, 0].tolist() == [1_000 >> 8, 30_000 >> 8, 255]


def test_rgba_drops_alpha():
    rgba = np.zeros((6, 6, 4), np.uint8)
    rgba[..., :3] = (10, 20, 30)
    rgba[..., 3] = 7
    buf = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(buf, format="PNG")
    out = decode_image(buf.getvalue())
    assert out.shape == (6, 6, 3) and out[0, 0].tolist() == [10, 20, 30]


def test_exif_orientation_is_applied():
    img = Image.new("RGB", (40, 20), (200, 0, 0))
    exif = Image.Exif()
    exif[0x0112] = 6  # rotate 90° clockwise to display
    buf = io.BytesIO()
    img.save(buf, format="JPEG", exif=exif.tobytes())
    assert decode_image(buf.getvalue()).shape == (40, 20, 3)


def test_read_image_names_the_path(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_image(tmp_path / "missing.png")
    with pytest.raises(InputError, match="is a directory"):
        read_image(tmp_path)
    bad = tmp_path / "photo.jpg"
    bad.write_bytes(b"GIF89a-not-really")
    with pytest.raises(InputError, match=str(bad)):
        read_image(bad)


def test_media_kind(tmp_path):
    png = tmp_path / "a.png"
    png.write_bytes(_png(np.zeros((4, 4, 3), np.uint8)))
    assert media_kind(png) == "image"
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(_png_header_only(60_000, 60_000))
    assert media_kind(bomb) == "image"  # read_image then says why it is refused
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"\0\1\2\3" * 100)
    with pytest.raises(InputError, match="neither an image nor a video"):
        media_kind(junk)
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    with pytest.raises(InputError, match="empty"):
        media_kind(empty)
