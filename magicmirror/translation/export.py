"""Export trained translation networks to ONNX (serving needs only ONNX Runtime) + metadata.

A weights folder holds:
  encoder_g.onnx  vertices (1, n, 3) float32 cm -> code (b, latent_y): G(μ_X(x)), and
                  residual (b, n, 3) cm: x outside the X VAE's linear span (MeshVAE.linear_residual)
  decoder.onnx    code (1, latent_y) -> vertices (1, n, 3) float32 cm: D_Y
  identity.onnx   vertices (b, n, 3) -> feature (b, 128): the caricature identity network
                  (E_Y then the Fig. 8 head), used by the quality benchmark
  styles.npz      the shape styles' operators (magicmirror.translation.styles.style_arrays):
                  mean, gain_<style>, common_<style> (n, 3) float32; written by write_styles
  serving.npz     expression_basis (latent_y, r) float32: orthonormal basis of Ȳ's expression
                  subspace, for the identity anchoring (magicmirror.translation.anchoring);
                  triangles (f, 3) int32, for the fold-safe strength (smoothing.apply_strength)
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
        code = self.vae_x.encode(vertices)[0].clamp(-CODE_CLIP, CODE_CLIP)
        return self.g(code), self.vae_x.linear_residual(vertices)


class Decoder(torch.nn.Module):
    def __init__(self, vae_y: MeshVAE):
        super().__init__()
        self.vae_y = vae_y

    def forward(self, code: torch.Tensor) -> torch.Tensor:
        return self.vae_y.decode(code)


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
    parts = {"encoder_g.onnx": (EncoderG(vae_x, g), x, ("vertices", "code", "residual"), False),
             "decoder.onnx": (Decoder(vae_y), code, ("code", "vertices"), False),
             "identity.onnx": (IdentityNet(vae_y, id_y), x, ("vertices", "feature"), True)}
    for name, (module, example, io, dynamic) in parts.items():
        tmp = out_dir / (name + ".part")
        _export(module, example, tmp, io, dynamic)
        tmp.replace(out_dir / name)
    basis = expression_basis(encode_all(vae_y, caricature_expr.vertices), caricature_expr.identity)
    with open(out_dir / "serving.npz.part", "wb") as fh:
        np.savez(fh, expression_basis=basis, triangles=np.asarray(triangles, np.int32))
    (out_dir / "serving.npz.part").replace(out_dir / "serving.npz")
    full = {**meta, "n_vertices": n, "triangles_sha256": triangles_checksum(triangles),
            "latent_x": vae_x.latent, "latent_y": vae_y.latent, "expression_basis_rank": int(basis.shape[1])}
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
