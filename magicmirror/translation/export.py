"""Export trained translation networks to ONNX (serving needs only ONNX Runtime) + metadata.

A weights folder holds:
  encoder_g.onnx  vertices (1, n, 3) float32 cm -> code (b, latent_y): G(μ_X(x)), and
                  residual (b, n, 3) cm: x outside the X VAE's linear span (MeshVAE.linear_residual)
  decoder.onnx    code (1, latent_y) -> vertices (1, n, 3) float32 cm: D_Y
                  With a proxy level (a mesh too big for the networks, e.g. ICT's 9,409 vertices)
                  both graphs stop on the proxy level: the encoder's second output is `projection`
                  (1, n_proxy, 3), MeshVAE.linear_projection, the decoder's `deviation` (1, n_proxy,
                  3), MeshVAE.decode_deviation, and serving up-samples them (serving.npz's up_*):
                  ONNX Runtime's Gather of 9,409 × 7 three-float rows cost ~0.6 ms a graph, a
                  sparse product ~0.05 ms. meta.json's "proxy_outputs" says which.
  identity.onnx   vertices (b, n, 3) -> feature (b, 128): the caricature identity network
                  (E_Y then the Fig. 8 head), used by the quality benchmark
  styles.npz      the shape styles' operators (magicmirror.translation.styles.style_arrays):
                  mean, gain_<style>, common_<style> (n, 3) float32; for a fine mesh also
                  expression_probes (p, n, 3) float16 (styles.expression_probes); written by write_styles
  serving.npz     expression_basis (latent_y, r) float32: orthonormal basis of Ȳ's expression
                  subspace, for the identity anchoring (magicmirror.translation.anchoring);
                  triangles (f, 3) int32, for the fold-safe strength (smoothing.apply_strength);
                  with proxy outputs also up_index (n, w) int64 and up_weight (n, w) float32 (the
                  proxy level -> the mesh), x_mean, y_mean (n, 3) float32 cm, x_scale, y_scale
  meta.json       face model, vertex count, triangle checksum, latent sizes, μ_smo, configs, losses
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch

from magicmirror.translation.anchoring import expression_basis
from magicmirror.translation.data import DomainSet
from magicmirror.translation.networks import Gather, IdentityHead, LatentMap, MeshVAE
from magicmirror.translation.styles import model_style_arrays
from magicmirror.translation.training import encode_all

FILES = ("encoder_g.onnx", "decoder.onnx", "identity.onnx", "serving.npz", "styles.npz", "meta.json")


# Serving clips the regular code to ±3σ of its (whitened) training distribution. Measured on a
# real tracked avatar (468-vertex builtin rig from photos): its face has energy in directions the
# generated identities barely vary in, whitening turns that into code entries of ~60σ and the
# caricature explodes (exaggeration 6×, ΔΘ correlation −0.2); clipped: 3.8× and 0.86.
CODE_CLIP = 3.0

# Graph operators up to this many (rows × columns) entries are exported as dense MatMuls: the
# coarse levels and the first pooling of the builtin mesh (117 × 468). Measured per frame on one
# thread: decoder 1.16 -> 0.99 ms, encoder 1.50 -> 1.41 ms against gathers everywhere.
DENSE_MAX_ENTRIES = 60_000


class EncoderG(torch.nn.Module):
    def __init__(self, vae_x: MeshVAE, g: LatentMap):
        super().__init__()
        self.vae_x, self.g = vae_x, g

    def forward(self, vertices: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        code = self.g(self.vae_x.encode(vertices)[0].clamp(-CODE_CLIP, CODE_CLIP))
        if proxy_outputs(self.vae_x):
            return code, self.vae_x.linear_projection(vertices)
        return code, self.vae_x.linear_residual(vertices)


class Decoder(torch.nn.Module):
    def __init__(self, vae_y: MeshVAE):
        super().__init__()
        self.vae_y = vae_y

    def forward(self, code: torch.Tensor) -> torch.Tensor:
        return self.vae_y.decode_deviation(code) if proxy_outputs(self.vae_y) else self.vae_y.decode(code)


def proxy_outputs(vae: MeshVAE) -> bool:
    """Whether the exported graphs stop on the VAE's proxy level (module docstring)."""
    return getattr(vae, "proxy_level", 0) > 0


def up_sampling_arrays(vae_x: MeshVAE, vae_y: MeshVAE) -> dict[str, np.ndarray]:
    """serving.npz's arrays for proxy outputs: the proxy level -> mesh operator and both domains'
    mean and scale (empty without a proxy level)."""
    if not proxy_outputs(vae_y):
        return {}
    up = vae_y.from_proxy
    index = up.index.reshape(up.rows, up.width).numpy()
    if not np.array_equal(index, vae_x.from_proxy.index.reshape(up.rows, up.width).numpy()):
        raise ValueError("the X and Y VAEs are on different proxy levels")
    return {"up_index": index.astype(np.int64), "up_weight": up.weight[:, :, 0, 0].numpy().astype(np.float32),
            "x_mean": vae_x.mean.numpy().astype(np.float32), "x_scale": np.float32(float(vae_x.scale)),
            "y_mean": vae_y.mean.numpy().astype(np.float32), "y_scale": np.float32(float(vae_y.scale))}


class IdentityNet(torch.nn.Module):
    def __init__(self, vae_y: MeshVAE, head: IdentityHead):
        super().__init__()
        self.vae_y, self.head = vae_y, head

    def forward(self, vertices: torch.Tensor) -> torch.Tensor:
        return self.head(self.vae_y.encode(vertices)[0])


def triangles_checksum(triangles: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(triangles, dtype=np.int32).tobytes()).hexdigest()[:16]


def _export(module: torch.nn.Module, example: torch.Tensor, path: Path, names: tuple[str, ...],
            dynamic: bool) -> None:
    """dynamic=False fixes the batch at the example's (1): every shape computation then folds into
    constants, which removes about a hundred tiny Shape/Concat/Reshape nodes from the per-frame path."""
    module.eval()
    for op in module.modules():
        if isinstance(op, Gather):
            op.prepare_export(DENSE_MAX_ENTRIES)
    # The TorchScript exporter: the torch.export-based one needs onnxscript, which we do not ship.
    torch.onnx.export(module, (example,), str(path), input_names=[names[0]], output_names=list(names[1:]),
                      dynamic_axes={n: {0: "batch"} for n in names} if dynamic else None,
                      opset_version=17, dynamo=False)


def export_models(out_dir: Path, vae_x: MeshVAE, vae_y: MeshVAE, id_y: IdentityHead, g: LatentMap,
                  triangles: np.ndarray, meta: dict, caricature_expr: DomainSet) -> Path:
    """Write the FILES into out_dir (created), via temporary names then renames. caricature_expr:
    the labelled Y set (identities × expressions), whose codes span Ȳ's expression subspace."""
    out_dir.mkdir(parents=True, exist_ok=True)
    n = int(vae_x.mean.shape[0])
    x = vae_x.mean[None].clone()
    with torch.no_grad():
        code = g(vae_x.encode(x)[0])
    proxy = proxy_outputs(vae_y)
    parts = {"encoder_g.onnx": (EncoderG(vae_x, g), x, ("vertices", "code", "projection" if proxy else "residual"),
                                False),
             "decoder.onnx": (Decoder(vae_y), code, ("code", "deviation" if proxy else "vertices"), False),
             "identity.onnx": (IdentityNet(vae_y, id_y), x, ("vertices", "feature"), True)}
    for name, (module, example, io, dynamic) in parts.items():
        tmp = out_dir / (name + ".part")
        _export(module, example, tmp, io, dynamic)
        tmp.replace(out_dir / name)
    basis = expression_basis(encode_all(vae_y, caricature_expr.vertices), caricature_expr.identity)
    with open(out_dir / "serving.npz.part", "wb") as fh:
        np.savez(fh, expression_basis=basis, triangles=np.asarray(triangles, np.int32),
                 **up_sampling_arrays(vae_x, vae_y))
    (out_dir / "serving.npz.part").replace(out_dir / "serving.npz")
    full = {**meta, "n_vertices": n, "triangles_sha256": triangles_checksum(triangles),
            "latent_x": vae_x.latent, "latent_y": vae_y.latent, "expression_basis_rank": int(basis.shape[1]),
            "proxy_outputs": proxy}
    (out_dir / "meta.json").write_text(json.dumps(full, indent=1) + "\n")
    return out_dir


def write_styles(out_dir: Path, model) -> Path:
    """out_dir/styles.npz for the FaceModel (no training needed: the styles are operators on the
    pack's mean face; `magicmirror train --styles-only` rewrites it after a style change)."""
    path = Path(out_dir) / "styles.npz"
    with open(path.with_name("styles.npz.part"), "wb") as fh:
        np.savez(fh, **model_style_arrays(model))
    path.with_name("styles.npz.part").replace(path)
    return path
