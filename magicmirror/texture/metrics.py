"""Figures of a fused texture that say whether a person would see its making: background leaking
onto the skin, seams between views (CIEDE2000 across label boundaries) and whether the labels show
through a style (boundary differences against same-distance pairs within one label)."""

from __future__ import annotations

import numpy as np
from skimage.color import deltaE_ciede2000, rgb2lab

from magicmirror.texture.labeling import grid_edges


def background_leak(labels: np.ndarray, source_pixel: np.ndarray, person_masks) -> float:
    """Share of labelled texels whose source pixel lies outside its view's person mask (prob < 0.5).

    labels (S, S) int, -1 none; source_pixel (S, S, 2) float (x, y); person_masks: per view (h, w)."""
    seen = labels >= 0
    if not seen.any():
        return 0.0
    lab, pix = labels[seen], source_pixel[seen]
    outside = np.zeros(len(lab), bool)
    for v, mask in enumerate(person_masks):
        sel = lab == v
        h, w = mask.shape
        x = np.clip(np.round(pix[sel, 0] - 0.5).astype(np.int64), 0, w - 1)
        y = np.clip(np.round(pix[sel, 1] - 0.5).astype(np.int64), 0, h - 1)
        outside[sel] = mask[y, x] < 0.5
    return float(outside.mean())


def _pairs(labels: np.ndarray):
    """4-neighbour texel pairs (p, q) of labelled texels, flat indices, and whether the labels differ."""
    p, q = grid_edges(labels >= 0)
    flat = labels.ravel()
    return p, q, flat[p] != flat[q]


def pair_delta_e(texture: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(k,) CIEDE2000 between the (S, S, 3) uint8 texture's texels p and q (flat indices)."""
    lab = rgb2lab(texture.reshape(-1, 1, 3)).reshape(-1, 3)
    return deltaE_ciede2000(lab[p], lab[q])


def seam_delta_e(texture: np.ndarray, labels: np.ndarray, max_pairs: int = 200_000, seed: int = 0) -> dict:
    """Median CIEDE2000 across label boundaries and between same-distance (4-neighbour) pairs within
    one label (a random sample of as many pairs, at most max_pairs): {"boundary", "within", "pairs"}."""
    p, q, cut = _pairs(labels)
    rng = np.random.default_rng(seed)
    bp, bq = p[cut], q[cut]
    if len(bp) > max_pairs:
        pick = rng.choice(len(bp), max_pairs, replace=False)
        bp, bq = bp[pick], bq[pick]
    inner = np.flatnonzero(~cut)
    inner = rng.choice(inner, min(len(inner), max(len(bp), 1000)), replace=False) if len(inner) else inner
    boundary = float(np.median(pair_delta_e(texture, bp, bq))) if len(bp) else 0.0
    within = float(np.median(pair_delta_e(texture, p[inner], q[inner]))) if len(inner) else 0.0
    return {"boundary": round(boundary, 3), "within": round(within, 3), "pairs": int(len(bp))}


def defect_share(labels: np.ndarray, source_pixel: np.ndarray, view: int, defect: np.ndarray,
                 region: np.ndarray | None = None) -> float:
    """Share of the region's (S, S) bool texels (default: all labelled) whose colour came from the
    (h, w) bool defect pixels of one view (a hand, a clipped highlight)."""
    region = labels >= 0 if region is None else region
    sel = region & (labels == view)
    h, w = defect.shape
    pix = source_pixel[sel]
    x = np.clip(np.round(pix[:, 0] - 0.5).astype(np.int64), 0, w - 1)
    y = np.clip(np.round(pix[:, 1] - 0.5).astype(np.int64), 0, h - 1)
    return float(defect[y, x].sum() / max(int(region.sum()), 1))
