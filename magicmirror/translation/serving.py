"""Per-frame 3D style translation with ONNX Runtime only (no torch): encode → G → anchor → smooth → decode.

The caricature is D_Y(ȳ*) plus the input's residual outside the X VAE's linear shape space, so a
real avatar keeps the personal detail the generated training space cannot represent (zero for
faces inside that space). Given the session's neutral face b0 (`neutral=` / `set_neutral`), each
code's identity part is anchored to b0's (magicmirror.translation.anchoring) before smoothing, and
the caricature's identity is the session's shape style (magicmirror.translation.styles):

    y_k = N(x_k) + (c(b0) − N(b0)),   N(x) = D_Y(ȳ*) + residual, c the style's operator,

so the network brings the expression (what x_k adds to b0) and the style the person's caricature
(c(b0) is what y is for the neutral face). Where the weights ship expression probes (a fine mesh:
styles.expression_safe), c(b0) − b0 first gives way around the thin parts that a full expression
would fold under it (a shut lid, a wide mouth's corners), so every frame keeps the same identity
instead of the frames that would fold losing their style. The offset is computed once per session and style:
every style costs the same per frame: one vector addition and one compiled pass over the mesh
that checks the frame is clean (smoothing.MeshGuard.is_clean). Without a neutral face (the paper's
per-frame codes) the output is the trained mapping's own, N(x).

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
from magicmirror.translation._proxy import up_sample
from magicmirror.translation.anchoring import anchor
from magicmirror.translation.hierarchy import edges_from_triangles
from magicmirror.translation.smoothing import FOLD_MARGIN, MAX_STRENGTH, LatentSmoother, MeshGuard, apply_strength
from magicmirror.translation.styles import (
    DEFAULT_STYLE,
    StyleOperator,
    expression_safe,
    get_style,
    operators_from_arrays,
    safe_caricature,
)

STYLES_FILE = "styles.npz"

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
        extra["proxy"] = ProxyOutputs.from_arrays(z) if meta.get("proxy_outputs") else None
    extra["styles"], extra["probes"] = {}, None
    if (d / STYLES_FILE).is_file():
        with np.load(d / STYLES_FILE, allow_pickle=False) as z:
            extra["styles"] = operators_from_arrays({k: z[k] for k in z.files})
            if "expression_probes" in z.files:
                extra["probes"] = z["expression_probes"].astype(np.float32)
    return meta, _session(d / "encoder_g.onnx", threads), _session(d / "decoder.onnx", threads), extra


class ProxyOutputs:
    """How a weights folder's proxy-level graph outputs (export.py) become full-mesh centimetres:
    the up-sampling U (n, n_proxy) as padded rows (index, weight (n, w)), and each domain's mean
    and scale. Each method is one compiled pass (_proxy.up_sample)."""

    def __init__(self, index: np.ndarray, weight: np.ndarray, x_mean: np.ndarray, x_scale: float,
                 y_mean: np.ndarray, y_scale: float):
        self.index = np.ascontiguousarray(index, np.int64)
        self.weight = np.ascontiguousarray(weight, np.float32)
        self.x_mean = np.ascontiguousarray(x_mean, np.float32)
        self.y_mean = np.ascontiguousarray(y_mean, np.float32)
        self.x_scale, self.y_scale = float(x_scale), float(y_scale)
        self.mean_shift = self.y_mean - self.x_mean

    @classmethod
    def from_arrays(cls, z) -> ProxyOutputs:
        return cls(z["up_index"], z["up_weight"], z["x_mean"], float(z["x_scale"]), z["y_mean"], float(z["y_scale"]))

    def _up(self, values: np.ndarray, scale: float, base: np.ndarray) -> np.ndarray:
        return up_sample(self.index, self.weight, np.ascontiguousarray(values, np.float32), scale,
                         np.ascontiguousarray(base, np.float32))

    def residual(self, x: np.ndarray, projection: np.ndarray) -> np.ndarray:
        """(n, 3) cm input and its (n_proxy, 3) linear projection -> (n, 3) cm, x outside it."""
        return self._up(projection, -self.x_scale, x - self.x_mean)

    def decoded(self, deviation: np.ndarray) -> np.ndarray:
        """(n_proxy, 3) decoded deviation -> (n, 3) cm, D_Y."""
        return self._up(deviation, self.y_scale, self.y_mean)

    def caricature(self, x: np.ndarray, deviation: np.ndarray, projection: np.ndarray) -> np.ndarray:
        """D_Y + residual(x) with one up-sampling: x + (ȳ − x̄) + U (s_Y·deviation − s_X·projection)."""
        return self._up(self.y_scale * deviation - self.x_scale * projection, 1.0, x + self.mean_shift)


class Translator:
    """One session's translator. translate() keeps the smoothing history; reset() clears it.
    With a neutral face set, every translated code is anchored to it (translate and
    translate_batch alike) and the caricature takes the shape style; without one, codes are per
    frame as in the paper."""

    def __init__(self, meta: dict, encoder: ort.InferenceSession, decoder: ort.InferenceSession,
                 expression_basis: np.ndarray, triangles: np.ndarray, mu_smo: float, strength: float,
                 styles: dict[str, StyleOperator] | None = None, proxy: ProxyOutputs | None = None,
                 probes: np.ndarray | None = None):
        self.meta = meta
        self._encoder, self._decoder, self._proxy = encoder, decoder, proxy
        self._basis = expression_basis.astype(np.float32)
        self._triangles = triangles
        self._edges = edges_from_triangles(triangles)
        self._guard = MeshGuard(triangles, self._edges, int(meta["n_vertices"]))
        self._styles = styles or {}
        self._probes = probes  # styles.expression_probes: what the session's identity change must stay clean on
        self.shape_style: str | None = DEFAULT_STYLE if DEFAULT_STYLE in self._styles else None
        self.style_share = 1.0  # the share of the style this person's face keeps (styles.safe_caricature)
        self._neutral_code: np.ndarray | None = None
        self._neutral: tuple[np.ndarray, np.ndarray] | None = None  # b0 and N(b0)
        self._offset: np.ndarray | None = None  # c(b0) − N(b0)
        self._identity_change: np.ndarray | None = None  # c(b0) − b0
        self.smoother = LatentSmoother(mu_smo)
        self.strength = strength

    @classmethod
    def create(cls, face_model_name: str, weights_dir: Path | None = None, *, mu_smo: float | None = None,
               strength: float = 1.0, threads: int = 1, neutral: np.ndarray | None = None,
               shape_style: str | None = None) -> Translator:
        """neutral: the session's neutral face b0 (n, 3) cm (the avatar's), for identity anchoring;
        shape_style: a name of styles.STYLES (None: classic, or the trained mapping's own caricature
        for a weights folder without styles.npz)."""
        d = Path(weights_dir) if weights_dir is not None else weights_dir_for(face_model_name)
        meta, enc, dec, extra = _load(str(d.resolve()), threads)
        if meta.get("face_model") != face_model_name:
            raise InputError(f"{d}: weights are for face model {meta.get('face_model')!r}, not {face_model_name!r}")
        apply_strength(np.zeros((1, 3)), np.zeros((1, 3)), strength)  # validates the range
        t = cls(meta, enc, dec, extra["expression_basis"], extra["triangles"],
                float(meta.get("mu_smo", 1e-3)) if mu_smo is None else mu_smo, strength, extra["styles"],
                extra["proxy"], extra["probes"])
        if shape_style is not None:
            t.set_shape_style(shape_style)
        t.set_neutral(neutral)
        return t

    def set_shape_style(self, name: str) -> None:
        """Use this shape style from the next frame on (mid-session too); InputError for an unknown
        name or a weights folder without styles (`magicmirror train --export-only` writes them)."""
        get_style(name)
        if name not in self._styles:
            raise InputError(f"shape style {name!r}: the {self.meta['face_model']} weights have no styles.npz "
                             "(run `magicmirror train --export-only`)")
        self.shape_style = name
        self._update_offset()

    def set_neutral(self, neutral: np.ndarray | None) -> None:
        """Anchor the codes to this neutral face (n, 3) cm from now on; None: no anchoring."""
        if neutral is None:
            self._neutral_code, self._neutral = None, None
        else:
            b0 = self._check(neutral)
            code, residual = self._encode(b0[None])
            self._neutral_code = code[0]
            self._neutral = (b0, self.decode(code)[0] + residual[0])
        self._update_offset()

    def _update_offset(self) -> None:
        """c(b0) − N(b0) for the current style and neutral face (None without either)."""
        self._offset, self.style_share = None, 1.0
        if self._neutral is None or self.shape_style is None:
            return
        b0, network_b0 = self._neutral
        styled, self.style_share = safe_caricature(self._styles[self.shape_style], b0, self._triangles, self._edges)
        if self._probes is not None:
            styled, _ = expression_safe(b0, styled, self._probes, self._triangles, self._edges)
        self._offset = (styled - network_b0).astype(np.float32)
        self._identity_change = (styled - b0).astype(np.float32)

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

    def _run_encoder(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One shape (n, 3) -> its code (latent_y,) and the graph's second output: the residual
        (n, 3) cm, or with proxy outputs the linear projection (n_proxy, 3)."""
        outs = self._encoder.run(None, {"vertices": x[None]})  # fixed batch of 1 (export.py)
        return outs[0][0], outs[1][0] if len(outs) > 1 else np.zeros_like(x)  # exports before the residual

    def _run_decoder(self, code: np.ndarray) -> np.ndarray:
        """(latent_y,) -> (n, 3) cm D_Y, or with proxy outputs the deviation (n_proxy, 3)."""
        return self._decoder.run(None, {"code": np.asarray(code, np.float32)[None]})[0][0]

    def _encode(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        codes, residuals = [], []
        for v in x:
            code, linear = self._run_encoder(v)
            codes.append(code)
            residuals.append(linear if self._proxy is None else self._proxy.residual(v, linear))
        return np.stack(codes), np.stack(residuals).astype(np.float32)

    def decode(self, codes: np.ndarray) -> np.ndarray:
        """(m, latent_y) -> (m, n, 3) cm caricatures D_Y(ȳ)."""
        out = [self._run_decoder(c) for c in np.asarray(codes, dtype=np.float32)]
        return np.stack(out if self._proxy is None else [self._proxy.decoded(d) for d in out]).astype(np.float32)

    def translate(self, vertices: np.ndarray, strength: float | None = None) -> np.ndarray:
        """One frame (n, 3) cm -> its caricature (n, 3) cm, smoothed in Ȳ with this session's history."""
        x = self._check(vertices)
        code, linear = self._run_encoder(x)
        decoded = self._run_decoder(self.smoother(self._anchored(code[None])[0]))
        y = decoded + linear if self._proxy is None else self._proxy.caricature(x, decoded, linear)
        return self._strengthened(x, y.astype(np.float32, copy=False), self.strength if strength is None else strength)

    def _strengthened(self, x: np.ndarray, y: np.ndarray, strength: float) -> np.ndarray:
        """x + s (y − x), clean. With a style, y gets the style's offset; where that frame would fold
        a triangle or grow an edge past 3× at s (an expression the network moves across a thin lip
        triangle of the styled face: 16 of 240 held-out shapes), the frame keeps the styled identity
        with its own expression and as much of the network's expression change as stays clean. Where
        that base is not clean either (the identity change folds under this expression), the frame
        takes the share of the identity change it can take cleanly, and the expression change on
        that: lowering the whole strength instead drew those frames near the regular face (ICT:
        identity within 0.970 -> 0.972). Without a style, the trained mapping's own policy
        (apply_strength)."""
        if self._offset is None:
            return apply_strength(x, y, strength, self._triangles, self._edges)
        if not 0.0 <= strength <= MAX_STRENGTH:
            apply_strength(x, y, strength)  # raises apply_strength's InputError
        if strength <= 0.0:
            return x.copy()
        y = y + self._offset
        full = (x + strength * (y - x)).astype(np.float32)
        if self._guard.is_clean(x, y, strength):
            return full
        base = x + strength * self._identity_change
        # is_clean is exact (MeshGuard), so a failed test needs no limits solved to say "not clean";
        # the limits are solved once, for the strength that is kept (ICT's big_head: ~1 ms a frame)
        if not self._guard.is_clean(x, base, 1.0):
            # this frame takes the share of the identity it can take cleanly, and its expression on that
            kept = x + self._guard.kept_strength(x, base, 1.0) * (base - x)
            return self._cleanest_blend(x, kept, kept + (full - base)).astype(np.float32)
        return self._cleanest_blend(x, base, full).astype(np.float32)

    def _cleanest_blend(self, x: np.ndarray, base: np.ndarray, full: np.ndarray, steps: int = 8) -> np.ndarray:
        """base + β (full − base) with the largest β in [0, 1] found clean against x (base is):
        FOLD_MARGIN of the way to base→full's first fold, else bisection below it."""
        hi = min(1.0, FOLD_MARGIN * self._guard.fold_limit(base, full))
        if self._guard.is_clean(x, base + hi * (full - base), 1.0):
            return base + hi * (full - base)
        lo = 0.0
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self._guard.is_clean(x, base + mid * (full - base), 1.0) else (lo, mid)
        return base + lo * (full - base)

    def translate_batch(self, vertices: np.ndarray, strength: float | None = None) -> np.ndarray:
        """Independent shapes (m, n, 3) -> (m, n, 3), no temporal smoothing (e.g. blendshapes)."""
        x = self._check(vertices)
        code, residual = self._encode(x)
        y = self.decode(self._anchored(code)) + residual
        s = self.strength if strength is None else strength
        return np.stack([self._strengthened(a, b, s) for a, b in zip(x, y, strict=True)])

    def reset(self) -> None:
        self.smoother.reset()
