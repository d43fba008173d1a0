"""Tell an image file from a video file by content, not by name."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Literal

from PIL import Image, UnidentifiedImageError

from magicmirror.errors import InputError
from magicmirror.media.video import open_video


def media_kind(path: str | Path) -> Literal["image", "video"]:
    """"image" if Pillow recognises the header, "video" if OpenCV decodes a frame; else InputError."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not path.is_file():
        raise InputError(f"{path}: not a regular file")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: the file is empty (zero bytes)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path):
                return "image"
    except UnidentifiedImageError:
        pass
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError):
        return "image"  # a recognised but damaged or huge image: read_image says what is wrong
    try:
        open_video(path)
    except InputError:
        raise InputError(f"{path}: neither an image nor a video that can be decoded") from None
    return "video"
