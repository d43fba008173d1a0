"""Per-frame 3D style translation with ONNX Runtime only (no torch): encode → G → anchor → smooth → decode.

The caricature is D_Y(ȳ*) plus the input's residual outside the X VAE's linear shape space, so a
real avatar keeps the personal detail the generated training space cannot represent (zero for
faces inside that space). Given the session's neutral face b0 (`neutral=` / `set_neutral`), each
code's identity part is anchored to b0's (magicmirror.translation.anchoring) before smoothing.

`Translator.create(name)` loads a weights folder (magicmirror.translation.export) once per process
and returns a per-session object holding the Eq. 22 smoother's state; several sessions share the
inference sessions. Vertices are (n, 3) float32 cm in the model frame with the pose removed.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np
import onnxruntime as ort

from magicmirror.errors import InputError
from magicmirror.translation.anchoring import anchor
from magicmirror.translation.smoothing import LatentSmoother, apply_strength

PACKAGED = Path(__file__).resolve().parents[1] / "data" / "translation"


def weights_dir_for(face_model_name: str, cache_dir: Path | None = None) -> Path:
    """The shipped folder for the builtin pack, else <cache_dir>/translation/<name> (trained at
    set-up or on demand, never shipped)."""
    shipped = PACKAGED / face_model_name
    if (shipped / "meta.json").is_file() or cache_dir is None:
        return shipped
    return Path(cache_dir) / "translation" / face_model_name


def _session(path: Path, threads: int) -> ort.InferenceSession:
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


@lru_cache(maxsize=8)
def _load(weights_dir: str, threads: int) -> tuple[dict, ort.InferenceSession, ort.InferenceSession, dict]:
    d = Path(weights_dir)
    if not (d / "meta.json").is_file():
        raise InputError(f"{d}: no translation weights (run `magicmirror train --face-model ...`)")
    if not (d / "serving.npz").is_file():
        raise InputError(f"{d}: weights from an older export (run `magicmirror train --export-only`)")
    meta = json.loads((d / "meta.json").read_text())
    with np.load(d / "serving.npz", allow_pickle=False) as z:
        extra = {k: z[k] for k in ("expression_basis", "triangles")}
    return meta, _session(d / "encoder_g.onnx", threads), _session(d / "decoder.onnx", threads), extra


class Translator:
    """One session's translator. translate() keeps the smoothing history; reset() clears it.
    With a neutral face set, every translated code is anchored to it (translate and
    translate_batch alike); without one, codes are per frame as in the paper."""

    def __init__(self, meta: dict, encoder: ort.InferenceSession, decoder: ort.InferenceSession,
                 expression_basis: np.ndarray, triangles: np.ndarray, mu_smo: float, strength: float):
        self.meta = meta
        self._encoder, self._decoder = encoder, decoder
        self._basis = expression_basis.astype(np.float32)
        self._triangles = triangles
        self._neutral_code: np.ndarray | None = None
        self.smoother = LatentSmoother(mu_smo)
        self.strength = strength

    @classmethod
    def create(cls, face_model_name: str, weights_dir: Path | None = None, *, mu_smo: float | None = None,
               strength: float = 1.0, threads: int = 1, neutral: np.ndarray | None = None) -> Translator:
        """neutral: the session's neutral face b0 (n, 3) cm (the avatar's), for identity anchoring."""
        d = Path(weights_dir) if weights_dir is not None else weights_dir_for(face_model_name)
        meta, enc, dec, extra = _load(str(d.resolve()), threads)
        if meta.get("face_model") != face_model_name:
            raise InputError(f"{d}: weights are for face model {meta.get('face_model')!r}, not {face_model_name!r}")
        apply_strength(np.zeros((1, 3)), np.zeros((1, 3)), strength)  # validates the range
        t = cls(meta, enc, dec, extra["expression_basis"], extra["triangles"],
                float(meta.get("mu_smo", 1e-3)) if mu_smo is None else mu_smo, strength)
        t.set_neutral(neutral)
        return t

    def set_neutral(self, neutral: np.ndarray | None) -> None:
        """Anchor the codes to this neutral face (n, 3) cm from now on; None: no anchoring."""
        self._neutral_code = None if neutral is None else self._encode(self._check(neutral)[None])[0][0]

    @property
    def n_vertices(self) -> int:
        return int(self.meta["n_vertices"])

    def _check(self, vertices: np.ndarray) -> np.ndarray:
        v = np.asarray(vertices, dtype=np.float32)
        if v.shape[-2:] != (self.n_vertices, 3) or not np.all(np.isfinite(v)):
            raise InputError(f"vertices {v.shape}: expected finite (…, {self.n_vertices}, 3) for "
                             f"face model {self.meta['face_model']}")
        return v

    def encode(self, vertices: np.ndarray) -> np.ndarray:
        """(m, n, 3) cm -> (m, latent_y) translated codes G(E_X(x)), anchored when a neutral is set."""
        return self._anchored(self._encode(self._check(vertices))[0])

    def _anchored(self, codes: np.ndarray) -> np.ndarray:
        return codes if self._neutral_code is None else anchor(codes, self._neutral_code, self._basis)

    def _encode(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # The per-frame graphs have a fixed batch of 1 (export.py): run shape by shape.
        outs = [self._encoder.run(None, {"vertices": v[None]}) for v in x]
        code = np.concatenate([o[0] for o in outs])
        residual = np.concatenate([o[1] for o in outs]) if len(outs[0]) > 1 else np.zeros_like(x)
        return code, residual

    def decode(self, codes: np.ndarray) -> np.ndarray:
        """(m, latent_y) -> (m, n, 3) cm caricatures D_Y(ȳ)."""
        codes = np.asarray(codes, dtype=np.float32)
        return np.concatenate([self._decoder.run(None, {"code": c[None]})[0] for c in codes])

    def translate(self, vertices: np.ndarray, strength: float | None = None) -> np.ndarray:
        """One frame (n, 3) cm -> its caricature (n, 3) cm, smoothed in Ȳ with this session's history."""
        x = self._check(vertices)
        code, residual = self._encode(x[None])
        y = self.decode(self.smoother(self._anchored(code)[0])[None])[0] + residual[0]
        return apply_strength(x, y, self.strength if strength is None else strength, self._triangles)

    def translate_batch(self, vertices: np.ndarray, strength: float | None = None) -> np.ndarray:
        """Independent shapes (m, n, 3) -> (m, n, 3), no temporal smoothing (e.g. blendshapes)."""
        x = self._check(vertices)
        code, residual = self._encode(x)
        y = self.decode(self._anchored(code)) + residual
        s = self.strength if strength is None else strength
        return np.stack([apply_strength(a, b, s, self._triangles) for a, b in zip(x, y, strict=True)])

    def reset(self) -> None:
        self.smoother.reset()
