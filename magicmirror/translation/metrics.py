"""Quality metrics of the translation (issue 6 acceptance): identity consistency, expression
transfer (landmark-angle correlation) and exaggeration."""

from __future__ import annotations

import numpy as np


def _cos(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = a / (np.linalg.norm(a, axis=-1, keepdims=True) + 1e-12)
    b = b / (np.linalg.norm(b, axis=-1, keepdims=True) + 1e-12)
    return a @ b.T


def identity_consistency(features: np.ndarray) -> dict[str, float]:
    """features (p, e, d): p people × e expressions. Mean cosine similarity over same-person pairs
    (within) and over different-person pairs (across), plus the 5th / 95th percentiles."""
    p, e, d = features.shape
    flat = features.reshape(p * e, d)
    sim = _cos(flat, flat)
    person = np.repeat(np.arange(p), e)
    same = person[:, None] == person[None, :]
    upper = np.triu(np.ones_like(sim, dtype=bool), 1)
    within, across = sim[same & upper], sim[~same & upper]
    return {"within_mean": float(within.mean()), "within_p5": float(np.percentile(within, 5)),
            "across_mean": float(across.mean()), "across_p95": float(np.percentile(across, 95))}


def angle_correlation(theta_in: np.ndarray, theta_out: np.ndarray) -> float:
    """Mean over shapes of the Pearson correlation of Θ(input) and Θ(output), (m, a) each."""
    a = theta_in - theta_in.mean(1, keepdims=True)
    b = theta_out - theta_out.mean(1, keepdims=True)
    r = (a * b).sum(1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) + 1e-12)
    return float(r.mean())


def expression_change_correlation(theta_in: np.ndarray, theta_out: np.ndarray, person: np.ndarray,
                                  neutral: np.ndarray) -> float:
    """Stricter: correlation of the change ΔΘ from each person's neutral shape, input vs output,
    pooled over all expressive shapes. person (m,) ids; neutral (m,) bool marks neutral shapes."""
    din, dout = [], []
    for pid in np.unique(person):
        rows = person == pid
        ref = rows & neutral
        if not ref.any():
            continue
        k = np.flatnonzero(rows & ~neutral)
        din.append(theta_in[k] - theta_in[ref][0])
        dout.append(theta_out[k] - theta_out[ref][0])
    a, b = np.concatenate(din).ravel(), np.concatenate(dout).ravel()
    return float(np.corrcoef(a, b)[0, 1])


def exaggeration_ratio(inputs: np.ndarray, outputs: np.ndarray, mean: np.ndarray) -> float:
    """Mean RMS distance of the outputs from the mean face over that of the inputs, (m, n, 3)."""
    def rms(v: np.ndarray) -> np.ndarray:
        return np.sqrt(((v - mean) ** 2).sum(-1).mean(-1))
    return float(rms(outputs).mean() / rms(inputs).mean())


def flipped(a: np.ndarray, b: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(..., f) bool: triangles whose orientation in b (..., n, 3) is opposite to that in a (a fold)."""
    def normals(v: np.ndarray) -> np.ndarray:
        t = v[..., triangles, :]
        return np.cross(t[..., 1, :] - t[..., 0, :], t[..., 2, :] - t[..., 0, :])
    return (normals(a) * normals(b)).sum(-1) < 0


def similarity_align(shapes: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(m, n, 3) shapes each moved onto reference (n, 3) by the best rotation, scale and translation
    (Umeyama's least squares, no reflection). Returns (m, n, 3) float64."""
    a = np.asarray(shapes, np.float64)
    a0 = a - a.mean(1, keepdims=True)
    r0 = np.asarray(reference, np.float64) - np.mean(reference, 0)
    u, s, vt = np.linalg.svd(np.einsum("mni,nj->mij", a0, r0))
    d = np.sign(np.linalg.det(u @ vt))
    s = s.copy()
    s[:, -1] *= d
    u = u.copy()
    u[:, :, -1] *= d[:, None]
    scale = s.sum(1) / (a0**2).sum((1, 2))
    return scale[:, None, None] * a0 @ (u @ vt) + np.mean(reference, 0)


def identification_ranks(regular: np.ndarray, caricature: np.ndarray, mean: np.ndarray,
                         centred: bool = True) -> np.ndarray:
    """(p,) bool: whether each caricature's (p, n, 3) nearest regular face (p, n, 3), by cosine of
    the similarity-aligned deviation from the mean face (n, 3), is its own (same index).

    centred: each set's descriptors have their own mean over people removed first, so what every
    caricature of a style shares (its common change) and what every regular face shares (e.g. the
    offset of real reconstructions from the pack's mean) is not taken for identity."""
    def descriptor(v: np.ndarray) -> np.ndarray:
        d = (similarity_align(v, mean) - mean).reshape(len(v), -1)
        if centred:
            d = d - d.mean(0)
        return d / (np.linalg.norm(d, axis=1, keepdims=True) + 1e-12)
    sim = descriptor(caricature) @ descriptor(regular).T
    return np.argmax(sim, 1) == np.arange(len(regular))


def identification_rank1(regular: np.ndarray, caricature: np.ndarray, mean: np.ndarray,
                         centred: bool = True) -> float:
    """Share of caricatures matched to their own regular face (identification_ranks)."""
    return float(np.mean(identification_ranks(regular, caricature, mean, centred)))


def distinctiveness(regular: np.ndarray, caricature: np.ndarray, mean: np.ndarray) -> dict[str, float]:
    """How a caricature (p, n, 3) relates to its person's regular face (p, n, 3) and the mean (n, 3).

    along: the caricature's deviation from the mean projected on the person's own, over the
    regular's (1: unchanged, 2: doubled), per person -> mean, median, 5th percentile, share ≥ 1.5;
    common_share: the norm of the mean change over people (what everyone gets) over the mean norm
    of the changes."""
    d = (regular - mean).reshape(len(regular), -1).astype(np.float64)
    c = (caricature - mean).reshape(len(regular), -1).astype(np.float64)
    along = (c * d).sum(1) / np.maximum((d * d).sum(1), 1e-12)
    change = c - d
    common = np.linalg.norm(change.mean(0)) / max(float(np.linalg.norm(change, axis=1).mean()), 1e-12)
    return {"along_mean": float(along.mean()), "along_median": float(np.median(along)),
            "along_p5": float(np.percentile(along, 5)), "share_along_ge_1_5": float(np.mean(along >= 1.5)),
            "common_share": float(common)}


def edge_ratio(a: np.ndarray, b: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(..., e) length of each edge (e, 2) in b (..., n, 3) over its length in a."""
    la = np.linalg.norm(a[..., edges[:, 1], :] - a[..., edges[:, 0], :], axis=-1)
    lb = np.linalg.norm(b[..., edges[:, 1], :] - b[..., edges[:, 0], :], axis=-1)
    return lb / np.maximum(la, 1e-12)
