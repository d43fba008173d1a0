"""`--style` values to stylizers. The one place in magicmirror.texture that reads files (a
reference image or an ONNX model the user names); everything else here is arrays in, arrays out.

Grammar: `none` | a name in NAMED_STYLES | `random` (uses the seed) | `reference:IMAGE` |
`onnx:MODEL.onnx` (or any path ending in `.onnx`).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.texture.stylize import (
    NAMED_STYLES,
    BuiltinStylizer,
    IdentityStylizer,
    OnnxStylizer,
    Stylizer,
    random_params,
    reference_params,
)

STYLE_HELP = "none | " + " | ".join(NAMED_STYLES) + " | random | reference:IMAGE | onnx:MODEL.onnx"


def read_reference(path: Path) -> np.ndarray:
    """(h, w, 3) uint8 RGB of a reference style image; InputError when it is not an image."""
    if not path.is_file():
        raise InputError(f"style reference {path}: no such file")
    data = np.fromfile(str(path), np.uint8)
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if bgr is None or bgr.size == 0:
        raise InputError(f"style reference {path}: not an image OpenCV can decode")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def load_onnx_stylizer(path: Path) -> OnnxStylizer:
    """An OnnxStylizer for a model file; InputError when it cannot be loaded or has wrong shapes."""
    import onnxruntime as ort

    if not path.is_file():
        raise InputError(f"ONNX style model {path}: no such file")
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    try:
        session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime's load errors have no common public base class
        raise InputError(f"ONNX style model {path}: cannot be loaded ({exc})") from exc
    return OnnxStylizer(session, name=str(path))


def stylizer_from_spec(spec: str, seed: int = 0) -> Stylizer:
    """The stylizer a `--style` value names; InputError for an unknown name or unusable file."""
    spec = spec.strip()
    if spec in ("", "none"):
        return IdentityStylizer()
    if spec in NAMED_STYLES:
        return BuiltinStylizer(NAMED_STYLES[spec], seed)
    if spec == "random":
        return BuiltinStylizer(random_params(seed), seed)
    if spec.startswith("reference:"):
        return BuiltinStylizer(reference_params(read_reference(Path(spec[len("reference:"):]))))
    if spec.startswith("onnx:"):
        return load_onnx_stylizer(Path(spec[len("onnx:"):]))
    if spec.lower().endswith(".onnx"):
        return load_onnx_stylizer(Path(spec))
    raise InputError(f"style {spec!r}: unknown; use {STYLE_HELP}")
