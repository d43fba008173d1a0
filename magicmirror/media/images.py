"""Decode user images into (h, w, 3) uint8 RGB, refusing what cannot or should not be decoded.

Pillow reads the header first, so an image over the pixel limit (a decompression bomb) is refused
before its pixels are decoded. Grey, palette, 16-bit, float and alpha images are converted to
8-bit RGB rather than refused; EXIF orientation is applied so the array is upright.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from magicmirror.errors import InputError

DEFAULT_MAX_PIXELS = 40_000_000

# Pillow's own bomb check is replaced by ours, which names the input and the limit.
_PIL_ERRORS = (OSError, SyntaxError, ValueError, Image.DecompressionBombError, EOFError)


def decode_image(data: bytes, max_pixels: int = DEFAULT_MAX_PIXELS, name: str = "image",
                 max_side: int | None = None) -> np.ndarray:
    """Encoded image bytes -> (h, w, 3) uint8 RGB; InputError naming `name` and the problem.

    With `max_side`, an image longer than that on a side comes out scaled to fit it, and a JPEG
    is decoded at 1/2, 1/4 or 1/8 scale to begin with (Pillow's draft), so a 40-Mpx photo costs
    a few Mpx of memory instead of 120 MB."""
    if not data:
        raise InputError(f"{name}: the file is empty (zero bytes)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(io.BytesIO(data))
    except UnidentifiedImageError:
        raise InputError(f"{name}: not an image in a known format (PNG, JPEG, WebP, BMP, TIFF, ...)") from None
    except Image.DecompressionBombError as exc:
        raise InputError(f"{name}: over the limit of {max_pixels:,} pixels, a decompression bomb ({exc})") from None
    except _PIL_ERRORS as exc:
        raise InputError(f"{name}: cannot read the image header ({exc})") from None
    w, h = img.size
    if w == 0 or h == 0:
        raise InputError(f"{name}: the image has zero size ({w}x{h})")
    if w * h > max_pixels:
        raise InputError(
            f"{name}: {w}x{h} = {w * h:,} pixels is over the limit of {max_pixels:,} "
            "(a decompression bomb or a needlessly large image)"
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            if max_side is not None and max(w, h) > max_side:
                img.draft(None, (max_side, max_side))  # JPEG only; a no-op for other formats
                img.load()
                img.thumbnail((max_side, max_side))
            img.load()
            img = ImageOps.exif_transpose(img)
    except _PIL_ERRORS as exc:
        raise InputError(f"{name}: the image data is truncated or corrupt ({exc})") from None
    return to_rgb8(img)


def read_image(path: str | Path, max_pixels: int = DEFAULT_MAX_PIXELS,
               max_side: int | None = None) -> np.ndarray:
    """Image file -> (h, w, 3) uint8 RGB (fit in max_side, see decode_image); InputError for a
    missing, unreadable or unusable file."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not an image") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({exc.strerror})") from None
    return decode_image(data, max_pixels=max_pixels, name=str(path), max_side=max_side)


def is_image(data: bytes) -> bool:
    """Whether the bytes start with a header Pillow recognises (no pixel decode)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            Image.open(io.BytesIO(data))
    except (UnidentifiedImageError, *_PIL_ERRORS):
        return False
    return True


def to_rgb8(img: Image.Image) -> np.ndarray:
    """A loaded Pillow image of any mode -> (h, w, 3) uint8 RGB (alpha dropped, high depth scaled)."""
    if img.mode in ("I;16", "I;16B", "I;16L", "I;16N", "I", "F"):
        arr = np.asarray(img)
        if img.mode == "F":
            top = max(float(np.nanmax(arr)), 1e-12) if arr.size else 1.0
            scale = 255.0 / (top if top > 1.0 else 1.0)
        elif img.mode == "I":
            top = int(arr.max()) if arr.size else 0
            scale = 255.0 / (65535 if top > 255 else 255)
        else:
            scale = 255.0 / 65535
        grey = np.clip(np.nan_to_num(arr.astype(np.float32)) * scale + 0.5, 0, 255).astype(np.uint8)
        return np.repeat(grey[:, :, None], 3, axis=2)
    if img.mode != "RGB":
        img = img.convert("RGBA" if "A" in img.getbands() or "transparency" in img.info else "RGB")
        if img.mode == "RGBA":
            img = img.convert("RGB")
    return np.ascontiguousarray(np.asarray(img, dtype=np.uint8))
