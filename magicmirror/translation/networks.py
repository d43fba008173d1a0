"""PyTorch networks of the VAE-CycleGAN (paper Fig. 5 and 8): mesh VAEs with Chebyshev graph
convolutions and mesh pooling, the identity head, the latent mappings G / F and the mesh
discriminators. Training-only: serving runs the ONNX exports (magicmirror.translation.serving).

Vertices are (batch, n, 3) float32 centimetres in the model frame; each VAE normalizes with its
own domain's mean shape and scale, stored as buffers so the exports take and return centimetres.
"""

from __future__ import annotations

import warnings

import numpy as np
import torch
from torch import nn

from magicmirror.translation.hierarchy import Hierarchy, Operator


class Gather(nn.Module):
    """y[r] = Σ_w weight[r, w] · x[index[r, w]] for vertex-major x (n_in, batch, c).

    The networks keep features vertex-major, (n, batch, c), so that the graph operators are plain
    (rows, n) × (n, batch·c) products with no transposes. Training multiplies by the equivalent
    sparse CSR matrix (several times faster forward + backward on a CPU than gather + scatter-add);
    the ONNX export uses gather, which ONNX Runtime runs fast for any topology, or a dense MatMul
    for small operators (prepare_export). All give the same numbers to float rounding."""

    def __init__(self, op: Operator, n_in: int):
        super().__init__()
        self.register_buffer("index", torch.from_numpy(op.index.reshape(-1).copy()))
        self.register_buffer("weight", torch.from_numpy(op.weight.copy())[:, :, None, None])
        self.rows, self.width = op.index.shape
        rows = torch.arange(self.rows).repeat_interleave(self.width)
        coo = torch.sparse_coo_tensor(torch.stack([rows, self.index]),
                                      torch.from_numpy(op.weight.reshape(-1).copy()), (self.rows, n_in))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "sparse CSR support is in beta"
            self._matrix = coo.coalesce().to_sparse_csr()

    def prepare_export(self, max_dense_entries: int) -> None:
        """Choose the exported form: one dense MatMul when the operator has at most
        max_dense_entries entries (the coarse levels: one node instead of four), else gathers over
        rows grouped by their number of non-zero weights (_width_groups). Set at export time
        from the index and weight buffers, so that modules pickled by older code export too."""
        if self.rows * self._matrix.shape[1] <= max_dense_entries:
            self.register_buffer("dense", self._matrix.to_dense(), persistent=False)
        else:
            self._groups = _width_groups(self.index.reshape(self.rows, self.width).numpy(),
                                         self.weight[:, :, 0, 0].numpy())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, b, c = x.shape
        if torch.onnx.is_in_onnx_export() and hasattr(self, "dense"):
            return (self.dense.to(x.dtype) @ x.reshape(n, b * c)).reshape(self.rows, b, c)
        if torch.onnx.is_in_onnx_export():
            groups = getattr(self, "_groups", None) or _width_groups(
                self.index.reshape(self.rows, self.width).numpy(), self.weight[:, :, 0, 0].numpy())
            parts = []
            for index, weight in groups.parts:
                # Neighbour-major, (width, rows, b, c): the weighted sum then adds whole contiguous
                # slabs, which ONNX Runtime's ReduceSum does several times faster than a sum over
                # an inner axis. The weights are constants of the full (width, rows, 1, c) shape:
                # ONNX Runtime's Mul broadcasting over a small inner axis (c = 3..8) ran ~3× slower
                # (measured on the ICT mesh's Laplacian: 3.2 -> 1.4 ms at c = 8 with the grouping).
                width, rows = weight.shape
                g = torch.index_select(x, 0, index).reshape(width, rows, b, c)
                w = weight.to(x.dtype)[:, :, None, None].expand(width, rows, 1, c).contiguous()
                parts.append((g * w).sum(0))
            out = parts[0] if len(parts) == 1 else torch.cat(parts, 0)
            return out if groups.order is None else torch.index_select(out, 0, groups.order)
        matrix = self._matrix if x.dtype == torch.float32 else self._matrix.to(x.dtype)
        return (matrix @ x.reshape(n, b * c)).reshape(self.rows, b, c)


class _WidthGroups:
    """Rows of a padded operator grouped by their count of non-zero weights, each group padded only
    to its own widest row: parts [(index (width·rows,) neighbour-major, weight (width, rows))], and
    order (rows,), the permutation back to the operator's row order (None when not regrouped)."""

    def __init__(self, parts: list[tuple[torch.Tensor, torch.Tensor]], order: torch.Tensor | None):
        self.parts, self.order = parts, order


def _width_groups(index: np.ndarray, weight: np.ndarray) -> _WidthGroups:
    """index, weight (rows, width) -> groups of rows by non-zero count rounded up to a power of two.

    Regrouped only when that saves at least half the padded entries: the ICT mesh's first pooling
    has clusters of 2 to 94 vertices, 2353 × 94 padded entries for 9409 real ones (measured per
    frame on one thread: 8.4 -> 0.4 ms at c = 8); a Laplacian's rows are near-uniform and stay one
    group (the extra gathers and the reordering would cost more than they save)."""
    nonzero = weight != 0
    order = np.argsort(~nonzero, axis=1, kind="stable")  # non-zero entries first in each row
    index, weight = np.take_along_axis(index, order, 1), np.take_along_axis(weight, order, 1)
    counts = np.maximum(nonzero.sum(1), 1)
    bucket = np.minimum(2 ** np.ceil(np.log2(counts)).astype(np.int64), index.shape[1])
    widths = np.unique(bucket)
    grouped = sum(int(w) * int(np.sum(bucket == w)) for w in widths)

    def part(rows: np.ndarray, width: int) -> tuple[torch.Tensor, torch.Tensor]:
        return (torch.from_numpy(np.ascontiguousarray(index[rows, :width].T).reshape(-1)),
                torch.from_numpy(np.ascontiguousarray(weight[rows, :width].T)))

    if len(widths) == 1 or 2 * grouped > index.size:
        return _WidthGroups([part(np.arange(len(index)), int(counts.max()))], None)
    members = [np.flatnonzero(bucket == w) for w in widths]
    inverse = np.argsort(np.concatenate(members))
    return _WidthGroups([part(r, int(w)) for r, w in zip(members, widths, strict=True)], torch.from_numpy(inverse))


class ChebConv(nn.Module):
    """Chebyshev spectral graph convolution of order K (Defferrard et al.) on one mesh level."""

    def __init__(self, laplacian: Operator, c_in: int, c_out: int, k: int):
        super().__init__()
        self.lap = Gather(laplacian, laplacian.index.shape[0])
        self.k = k
        self.linear = nn.Linear(k * c_in, c_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        terms = [x]
        if self.k > 1:
            terms.append(self.lap(x))
        for _ in range(2, self.k):
            terms.append(2 * self.lap(terms[-1]) - terms[-2])
        return self.linear(torch.cat(terms, dim=-1))


class MeshVAE(nn.Module):
    """Encoder: ChebConv → ELU → pool per level; dense → (μ, log σ²). Decoder mirrors it.

    hierarchy: the pooling levels; channels: one per pooling level (16, 32, 64); latent: 200 (X)
    or 350 (Y); mean (n, 3) and scale (float) normalize the domain.

    proxy_level (ours): the level the network runs on. Above 0, the input's deviation from the
    mean face is first pooled to that level (one composed operator), the convolutions and the
    linear (PCA) paths act there, and the decoder's output deviation is up-sampled back to the
    full mesh; the mean face keeps its full detail. The caricature style (nose, chin, jaw, ...)
    is coarse, and the input's finer detail reaches the output through the residual
    (linear_residual), so the ICT face (9,409 vertices) runs on its 589-vertex level at about
    the builtin mesh's cost instead of 52 ms a frame on the full mesh."""

    def __init__(self, hierarchy: Hierarchy, mean: np.ndarray, scale: float, latent: int,
                 channels: tuple[int, ...] = (16, 32, 64), k: int = 6, proxy_level: int = 0):
        super().__init__()
        self.proxy_level = proxy_level
        if proxy_level > 0:
            self.to_proxy = Gather(hierarchy.down_to(proxy_level), hierarchy.sizes[0])
            self.from_proxy = Gather(hierarchy.up_from(proxy_level), hierarchy.sizes[proxy_level])
            hierarchy = hierarchy.from_level(proxy_level)
        levels = len(hierarchy.down)
        chans = (list(channels) + [channels[-1]] * levels)[:levels]
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("scale", torch.tensor(float(scale)))
        self.latent = latent
        self.enc_convs = nn.ModuleList()
        self.enc_pools = nn.ModuleList()
        c = 3
        for lvl in range(levels):
            self.enc_convs.append(ChebConv(hierarchy.laplacians[lvl], c, chans[lvl], k))
            self.enc_pools.append(Gather(hierarchy.down[lvl], hierarchy.sizes[lvl]))
            c = chans[lvl]
        self.bottleneck = (hierarchy.sizes[-1], c)
        flat = hierarchy.sizes[-1] * c
        self.fc_mu = nn.Linear(flat, latent)
        self.fc_logvar = nn.Linear(flat, latent)
        self.fc_dec = nn.Linear(latent, flat)
        self.dec_ups = nn.ModuleList()
        self.dec_convs = nn.ModuleList()
        for lvl in reversed(range(levels)):
            c_out = chans[lvl - 1] if lvl > 0 else chans[0]
            self.dec_ups.append(Gather(hierarchy.up[lvl], hierarchy.sizes[lvl + 1]))
            self.dec_convs.append(ChebConv(hierarchy.laplacians[lvl], c, c_out, k))
            c = c_out
        self.out_conv = ChebConv(hierarchy.laplacians[0], c, 3, k)
        self.act = nn.ELU()
        # Linear paths beside the graph-convolution paths (ours): initialised to the training
        # set's whitened principal components they make the VAE start as PCA, and the
        # convolutions learn the non-linear residual. Measured: the reconstruction error after a
        # few CPU epochs drops several-fold; the cost is two (3n × latent) products per shape.
        n = hierarchy.sizes[0]  # the proxy level's
        self.enc_skip = nn.Linear(3 * n, latent, bias=False)
        self.dec_skip = nn.Linear(latent, 3 * n, bias=False)

    def _pooled(self, h: torch.Tensor) -> torch.Tensor:
        """(n, b, c) on the full mesh -> (n_proxy, b, c); the identity without a proxy level."""
        return self.to_proxy(h) if getattr(self, "proxy_level", 0) else h

    def _unpooled(self, h: torch.Tensor) -> torch.Tensor:
        """(n_proxy, b, c) -> (n, b, c) on the full mesh; the identity without a proxy level."""
        return self.from_proxy(h) if getattr(self, "proxy_level", 0) else h

    def _normalized(self, vertices: torch.Tensor) -> torch.Tensor:
        """(b, n, 3) cm -> (n_proxy, b, 3) the pooled deviation from the mean face, in scale units."""
        return self._pooled(((vertices - self.mean) / self.scale).transpose(0, 1))

    @torch.no_grad()
    def init_linear_paths(self, vertices: np.ndarray) -> None:
        """Set the linear paths to the whitened PCA of vertices (m, n, 3) cm (pooled to the proxy
        level) and zero the convolution paths' last layers, so that the VAE starts as that PCA."""
        z = self._normalized(torch.from_numpy(np.ascontiguousarray(vertices, np.float32)))
        z = z.transpose(0, 1).reshape(len(vertices), -1).double().numpy()
        _, s, vt = np.linalg.svd(z, full_matrices=False)
        # Only components with real variance: whitening a rounding-noise direction would amplify
        # any off-span input (a real avatar's face) by ~1e6 in that code entry.
        k = int(min(self.latent, np.sum(s > 1e-4 * s[0])))
        std = s[:k] / np.sqrt(max(1, len(z) - 1))
        self.enc_skip.weight.zero_()
        self.dec_skip.weight.zero_()
        self.enc_skip.weight[:k] = torch.from_numpy((vt[:k] / std[:, None]).astype(np.float32))
        self.dec_skip.weight[:, :k] = torch.from_numpy((vt[:k].T * std[None, :]).astype(np.float32))
        for layer in (self.fc_mu, self.out_conv.linear):
            layer.weight.zero_()
            layer.bias.zero_()
        # Start with a small posterior σ (e^-4): unit noise in whitened PCA space would be as
        # large as the data's own variation.
        self.fc_logvar.weight.zero_()
        self.fc_logvar.bias.fill_(-8.0)

    def encode(self, vertices: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(b, n, 3) cm -> μ, log σ² each (b, latent)."""
        h = self._normalized(vertices)
        for conv, pool in zip(self.enc_convs, self.enc_pools, strict=True):
            h = pool(self.act(conv(h)))
        h = h.transpose(0, 1).reshape(vertices.shape[0], -1)
        return self.fc_mu(h) + self.whitened(vertices), self.fc_logvar(h)

    def whitened(self, vertices: torch.Tensor) -> torch.Tensor:
        """(b, n, 3) cm -> (b, latent) the linear (whitened PCA) path, computed in float64.

        Its rows for the low-variance components have weights of ~1/σ (up to ~440 on the builtin
        X set): their products with a face are sums of large terms that cancel to a small code, and
        float32 loses ~1.6e-3 code units there (measured against float64), which the decoder turns
        into ~5e-4 cm, more than the 1e-4 cm ONNX and PyTorch must agree to. In float64 both agree
        to ~1e-5 cm, at ~0.05 ms a frame. The pooling to the proxy level runs in float64 too."""
        x = ((vertices.double() - self.mean.double()) / self.scale.double()).transpose(0, 1)
        x = self._pooled(x).transpose(0, 1)
        return (x.reshape(x.shape[0], -1) @ self.enc_skip.weight.double().T).to(vertices.dtype)

    def linear_projection(self, vertices: torch.Tensor) -> torch.Tensor:
        """(b, n, 3) cm -> (b, n_proxy, 3): the linear (PCA) paths' reconstruction of each shape's
        deviation from the mean, in scale units on the proxy level (the network's own level)."""
        return self.dec_skip(self.whitened(vertices)).reshape(vertices.shape[0], -1, 3)

    def linear_residual(self, vertices: torch.Tensor) -> torch.Tensor:
        """(b, n, 3) cm -> the part of each shape outside the linear (PCA) paths' span, cm: the
        personal detail the domain's shape space cannot represent (zero on training shapes
        without a proxy level; with one, also the detail finer than the proxy level)."""
        back = self.linear_projection(vertices).transpose(0, 1)
        return vertices - self.mean - self.scale * self._unpooled(back).transpose(0, 1)

    def decode_deviation(self, z: torch.Tensor) -> torch.Tensor:
        """(b, latent) -> (b, n_proxy, 3): the decoded deviation from the mean, in scale units on
        the proxy level (decode's output before the up-sampling to the full mesh)."""
        h = self.fc_dec(z).reshape(z.shape[0], *self.bottleneck).transpose(0, 1)
        for up, conv in zip(self.dec_ups, self.dec_convs, strict=True):
            h = self.act(conv(up(h)))
        skip = self.dec_skip(z).reshape(z.shape[0], -1, 3).transpose(0, 1)
        return (self.out_conv(h) + skip).transpose(0, 1)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """(b, latent) -> (b, n, 3) cm."""
        return self.mean + self.scale * self._unpooled(self.decode_deviation(z).transpose(0, 1)).transpose(0, 1)

    def forward(self, vertices: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        mu, logvar = self.encode(vertices)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar) if self.training else mu
        return self.decode(z), mu, logvar


class IdentityHead(nn.Module):
    """Fig. 8's face-recognition branch: latent μ -> 128-d feature; plus the softmax layer (α, β)
    and the feature centres C of Eq. 15."""

    def __init__(self, latent: int, identities: int, feature: int = 128, hidden: int = 256):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(latent, hidden), nn.ReLU(), nn.Linear(hidden, feature))
        self.classifier = nn.Linear(feature, identities)
        self.centres = nn.Parameter(torch.zeros(identities, feature))

    def forward(self, mu: torch.Tensor) -> torch.Tensor:
        return self.net(mu)


class LatentMap(nn.Module):
    """G: X̄ -> Ȳ or F: Ȳ -> X̄, an MLP with a linear skip path (the mapping is near-linear)."""

    def __init__(self, d_in: int, d_out: int, hidden: int = 512):
        super().__init__()
        self.skip = nn.Linear(d_in, d_out)
        self.net = nn.Sequential(nn.Linear(d_in, hidden), nn.LeakyReLU(0.2),
                                 nn.Linear(hidden, hidden), nn.LeakyReLU(0.2), nn.Linear(hidden, d_out))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.skip(z) + self.net(z)


class MeshDiscriminator(nn.Module):
    """D_X / D_Y on decoded meshes: normalize, one ChebConv + pool, then an MLP to a logit."""

    def __init__(self, hierarchy: Hierarchy, mean: np.ndarray, scale: float, channels: int = 8,
                 hidden: int = 256, k: int = 3, proxy_level: int = 0):
        super().__init__()
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("scale", torch.tensor(float(scale)))
        self.proxy_level = proxy_level
        if proxy_level > 0:  # as MeshVAE's: the discriminator sees the pooled shape
            self.to_proxy = Gather(hierarchy.down_to(proxy_level), hierarchy.sizes[0])
            hierarchy = hierarchy.from_level(proxy_level)
        self.conv = ChebConv(hierarchy.laplacians[0], 3, channels, k)
        self.pool = Gather(hierarchy.down[0], hierarchy.sizes[0])
        self.mlp = nn.Sequential(nn.Linear(hierarchy.sizes[1] * channels, hidden), nn.LeakyReLU(0.2),
                                 nn.Linear(hidden, 1))

    def forward(self, vertices: torch.Tensor) -> torch.Tensor:
        h = ((vertices - self.mean) / self.scale).transpose(0, 1)
        if getattr(self, "proxy_level", 0):
            h = self.to_proxy(h)
        h = self.pool(torch.nn.functional.leaky_relu(self.conv(h), 0.2))
        return self.mlp(h.transpose(0, 1).reshape(vertices.shape[0], -1)).squeeze(-1)


class ShapeMap(nn.Module):
    """The ablation of 6.2: G or F directly on vertex coordinates (no VAE embedding)."""

    def __init__(self, mean_in: np.ndarray, mean_out: np.ndarray, scale: float, hidden: int = 512):
        super().__init__()
        n = mean_in.shape[0]
        self.register_buffer("mean_in", torch.as_tensor(mean_in, dtype=torch.float32))
        self.register_buffer("mean_out", torch.as_tensor(mean_out, dtype=torch.float32))
        self.scale = float(scale)
        self.map = LatentMap(3 * n, 3 * n, hidden)

    def forward(self, vertices: torch.Tensor) -> torch.Tensor:
        h = ((vertices - self.mean_in) / self.scale).reshape(vertices.shape[0], -1)
        return self.mean_out + self.scale * self.map(h).reshape(vertices.shape)
