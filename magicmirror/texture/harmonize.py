"""Make the views agree before the graph cut chooses between them: per-view photometric gain fields
solved on the overlaps, and rejection of samples that disagree with the other views (a hand over
the face, a clipped highlight).

Model: the colour view i records at texel u is c_i(u) = albedo(u) * exp(g_i(u)) per RGB channel,
with g_i a smooth field over UV: bilinear on a GAIN_GRID x GAIN_GRID lattice. Its mean is the view's
exposure and white balance; its variation is the low-frequency lighting change between views (the
Eq. 1 shading of a head that turned under a fixed light, which a constant gain cannot undo). For
every two views seeing a texel, log c_i - log c_j = g_i(u) - g_j(u): sparse linear least squares in
all lattices, with the reference view (the one that sees the most of the face, best) held at 0,
Huber-reweighted (a hand or a highlight is an outlier, not a gain), and a membrane term that keeps
each field smooth and lets it extend over texels only one view sees.
"""

from __future__ import annotations

from collections.abc import Iterator

import cv2
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

GAIN_GRID = 24         # lattice nodes per UV side (~1 cm apart on a face)
DARK = 0.03            # colours below this carry no usable ratio
HUBER = 0.1            # log-ratio scale above which a pair counts as an outlier
SMOOTH = 0.1           # membrane weight, relative to the mean samples per lattice node
MAX_LOG_GAIN = 1.0     # gains beyond e (2.7x) either way are clipped: not a gain any more
OUTLIER_DE = 12.0      # Lab distance to the other views' median above which a sample is rejected ...
OUTLIER_RATIO = 3.0    # ... when it is also this many times the typical distance of the views
MIN_SAMPLES = 200      # pairs overlapping on fewer samples are ignored


def reference_view(visible: np.ndarray, score: np.ndarray) -> int:
    """The view with the largest sum of Eq. 5 scores over the texels it sees; visible, score (v, m)."""
    return int(np.argmax(np.where(visible, score, 0.0).sum(axis=1)))


def lattice_weights(uv: np.ndarray, grid: int = GAIN_GRID) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear interpolation of texel positions uv (m, 2) in [0, 1] on the grid x grid lattice:
    ((m, 4) int64 node indices, (m, 4) float64 weights)."""
    x = np.clip(uv * (grid - 1), 0.0, grid - 1 - 1e-6)
    i0 = np.floor(x).astype(np.int64)
    f = x - i0
    cols, vals = [], []
    for dx in (0, 1):
        for dy in (0, 1):
            vals.append((f[:, 0] if dx else 1 - f[:, 0]) * (f[:, 1] if dy else 1 - f[:, 1]))
            cols.append((i0[:, 1] + dy) * grid + i0[:, 0] + dx)
    return np.stack(cols, axis=1), np.stack(vals, axis=1)


def _interpolate(nodes: np.ndarray, weights: np.ndarray, lattice: np.ndarray) -> np.ndarray:
    """(m,) values of a flat lattice at the samples given by lattice_weights' (nodes, weights)."""
    return (lattice[nodes] * weights).sum(axis=1)


def _membrane(grid: int) -> sp.csr_matrix:
    """(e, grid^2) differences between 4-neighbour lattice nodes."""
    idx = np.arange(grid * grid).reshape(grid, grid)
    a = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    b = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    e = np.arange(len(a))
    return sp.csr_matrix((np.r_[np.ones(len(a)), -np.ones(len(a))], (np.r_[e, e], np.r_[a, b])),
                         shape=(len(a), grid * grid))


def solve_gains(colour: np.ndarray, usable: np.ndarray, uv: np.ndarray, reference: int,
                iterations: int = 2, grid: int = GAIN_GRID) -> np.ndarray:
    """(v, 3, grid, grid) per-view, per-channel log-gain lattices (0 for the reference view and for
    views that overlap no other).

    colour (v, m, 3) float RGB in [0, 1]; usable (v, m) bool, the samples that may be compared
    (visible, not clipped); uv (m, 2) the texels' positions in [0, 1].
    """
    n_views, n_nodes = colour.shape[0], grid * grid
    ok = usable & (colour.min(axis=2) > DARK)
    log_c = np.log(np.maximum(colour, DARK))
    basis = lattice_weights(uv, grid)
    pairs = [(i, j) for i in range(n_views) for j in range(i + 1, n_views) if (ok[i] & ok[j]).sum() >= MIN_SAMPLES]
    unknown = [v for v in range(n_views) if v != reference and any(v in p for p in pairs)]
    out = np.zeros((n_views, 3, n_nodes))
    if not unknown or not pairs:
        return out.reshape(n_views, 3, grid, grid)
    col = {v: k for k, v in enumerate(unknown)}
    picks = [(i, j, np.flatnonzero(ok[i] & ok[j])) for i, j in pairs]
    bases = [(basis[0][both], basis[1][both]) for _, _, both in picks]
    membrane = _membrane(grid)
    smooth = membrane.T @ membrane
    lam = SMOOTH * sum(len(b) for _, _, b in picks) / (len(unknown) * n_nodes)
    zero = np.zeros((n_nodes, 3))
    resid = [log_c[i, both] - log_c[j, both] for i, j, both in picks]  # (k, 3) each
    weights = [np.ones(len(r)) for r in resid]
    for _ in range(iterations):  # one weight per sample for all three channels: one factorization
        x = _normal_solve(picks, bases, resid, weights, col, n_nodes, lam * smooth)
        for n, ((i, j, _), (nodes, vals), r) in enumerate(zip(picks, bases, resid, strict=True)):
            diff = x.get(i, zero) - x.get(j, zero)
            pred = np.einsum("mk,mkc->mc", vals, diff[nodes])
            weights[n] = np.minimum(1.0, HUBER / np.maximum(np.abs(pred - r).mean(axis=1), 1e-9))
    for v, lattice in x.items():
        out[v] = lattice.T
    return np.clip(out, -MAX_LOG_GAIN, MAX_LOG_GAIN).reshape(n_views, 3, grid, grid)


def _normal_solve(picks, bases, resid, weights, col, n_nodes, smooth) -> dict[int, np.ndarray]:
    """Weighted normal equations of sum over pairs |B (x_i - x_j) - r|^2 plus the membrane, as one
    sparse matrix (each node couples with its 3 x 3 lattice neighbours); three right-hand sides, one
    per channel. Returns {view: (n_nodes, 3) lattice} for the unknown views."""
    k = len(col)
    size = k * n_nodes
    lhs = np.zeros((size, size))  # accumulated densely: as COO the duplicates cost a sort of m * 64 entries
    rhs = np.zeros((size, 3))
    for (i, j, _), (nodes, vals), r, w in zip(picks, bases, resid, weights, strict=True):
        outer = (vals[:, :, None] * vals[:, None, :] * w[:, None, None]).ravel()
        pair_index = (nodes[:, :, None] * n_nodes + nodes[:, None, :]).ravel()
        block = np.bincount(pair_index, outer, n_nodes * n_nodes).reshape(n_nodes, n_nodes)
        weighted = vals[:, :, None] * (w[:, None] * r)[:, None, :]  # (m, 4, 3)
        for a, sa in ((i, 1.0), (j, -1.0)):
            if a not in col:
                continue
            rows = slice(col[a] * n_nodes, (col[a] + 1) * n_nodes)
            for c in range(3):
                rhs[rows, c] += sa * np.bincount(nodes.ravel(), weighted[..., c].ravel(), n_nodes)
            for b, sb in ((i, 1.0), (j, -1.0)):
                if b in col:
                    lhs[rows, col[b] * n_nodes:(col[b] + 1) * n_nodes] += sa * sb * block
    lhs = (sp.csr_matrix(lhs) + sp.kron(sp.eye(k), sp.csr_matrix(smooth)) + 1e-6 * sp.eye(size)).tocsc()
    x = spla.splu(lhs).solve(rhs)  # sparse LU: no BLAS threads (services share cores)
    return {v: x[c * n_nodes:(c + 1) * n_nodes] for v, c in col.items()}


def apply_gains(colour: np.ndarray, uv: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """(v, m, 3) colours divided by each view's gain field exp(g_i(uv)), clipped to [0, 1]."""
    nodes, weights = lattice_weights(uv, gains.shape[-1])
    flat = gains.reshape(gains.shape[0], 3, -1)
    log_gain = np.stack([np.stack([_interpolate(nodes, weights, flat[v, c]) for c in range(3)], axis=1)
                         for v in range(len(flat))])  # (v, m, 3)
    return np.clip(colour * np.exp(-log_gain), 0.0, 1.0).astype(np.float32)


def gain_images(gains: np.ndarray, size: int, base: int = 256) -> Iterator[np.ndarray]:
    """Per view, (size, size, 3) float32 log gains of every texel (row 0 at v = 1, like the texture):
    the lattices evaluated exactly on a base x base grid, then bilinearly resized (time); one view at
    a time (memory)."""
    row, col = np.divmod(np.arange(base * base), base)
    uv = np.stack([(col + 0.5) / base, (row + 0.5) / base], axis=1)
    nodes, weights = lattice_weights(uv, gains.shape[-1])
    flat = gains.reshape(gains.shape[0], 3, -1)
    for v in range(len(flat)):
        small = np.stack([_interpolate(nodes, weights, flat[v, c]) for c in range(3)], axis=1)
        yield cv2.resize(small.reshape(base, base, 3).astype(np.float32), (size, size), interpolation=cv2.INTER_LINEAR)


def to_lab(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) float RGB in [0, 1] (sRGB) -> (..., 3) float32 CIELAB (L in 0..100)."""
    flat = np.ascontiguousarray(np.asarray(rgb, np.float32).reshape(-1, 1, 3))
    return cv2.cvtColor(flat, cv2.COLOR_RGB2LAB).reshape(np.shape(rgb))


def _masked_median(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Median over axis 0 of values (v, n[, c]) where mask (v, n); NaN where no value is usable."""
    m = mask if values.ndim == 2 else mask[..., None]
    s = np.sort(np.where(m, values, np.inf), axis=0)
    count = mask.sum(axis=0)
    lo, hi = np.maximum(count - 1, 0) // 2, count // 2
    if values.ndim == 3:
        lo, hi = lo[:, None], hi[:, None]
    med = 0.5 * (np.take_along_axis(s, lo[None], 0)[0] + np.take_along_axis(s, hi[None], 0)[0])
    return np.where((count > 0) if values.ndim == 2 else (count > 0)[:, None], med, np.nan)


def consensus_outliers(colour: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """(v, n) bool: samples far from the median of the views where at least three views see them.

    colour (v, n, 3) float RGB in [0, 1], already harmonized and low-passed (so small misregistrations
    do not count); usable (v, n) bool. A view differing by more than OUTLIER_DE (CIE76) and by
    OUTLIER_RATIO times the views' median distance shows something the others do not: an occluder.
    """
    lab = to_lab(colour)
    median = _masked_median(lab, usable)
    dist = np.linalg.norm(lab - np.nan_to_num(median)[None], axis=2)
    typical = np.nan_to_num(_masked_median(dist, usable), nan=0.0)
    return usable & (usable.sum(axis=0) >= 3)[None] & (dist > OUTLIER_DE) & (dist > OUTLIER_RATIO * typical[None])


def overlap_delta_e(colour: np.ndarray, usable: np.ndarray) -> float:
    """Mean CIE76 Lab distance between every two views' colours (v, m, 3) where both are usable (v, m)."""
    lab = to_lab(colour)
    total, count = 0.0, 0
    for i in range(len(lab)):
        for j in range(i + 1, len(lab)):
            both = usable[i] & usable[j]
            if both.any():
                total += float(np.linalg.norm(lab[i, both] - lab[j, both], axis=1).sum())
                count += int(both.sum())
    return total / max(count, 1)
