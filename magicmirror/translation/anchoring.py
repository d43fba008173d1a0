"""Identity anchoring of the translated codes to the session's neutral face (ours, beyond the paper).

The paper keeps a person's identity through the sequence with L_pair and the Eq. 22 smoothing;
still, each frame's translated code ȳ_k = G(E_X(x_k)) drifts in identity as the expression changes
(G is non-linear, and expressions were never paired with identities in Ȳ). A session knows the
user's neutral face b0, so a frame's code is taken as

    ȳ_k* = ȳ_0 + P (ȳ_k − ȳ_0),   ȳ_0 = G(E_X(b0)),

with P the orthogonal projector onto the expression subspace of Ȳ: the span of the
within-identity variation of the caricature VAE's codes over its labelled training set (the same
identity under many expressions). What a frame adds to the neutral face is kept where caricatures
of one person vary, i.e. its expression, and the directions along which people differ stay at b0's.
"""

from __future__ import annotations

import numpy as np


def expression_basis(codes: np.ndarray, identity: np.ndarray, energy: float = 0.999) -> np.ndarray:
    """(d, r) float32 orthonormal basis of the within-identity variation of codes (m, d), labelled
    by identity (m,) int: the principal directions of each code's deviation from its identity's
    mean code, as many as hold `energy` of that variation."""
    codes = np.asarray(codes, np.float64)
    ids, inverse = np.unique(identity, return_inverse=True)
    means = np.zeros((len(ids), codes.shape[1]))
    np.add.at(means, inverse, codes)
    means /= np.bincount(inverse, minlength=len(ids))[:, None]
    _, s, vt = np.linalg.svd(codes - means[inverse], full_matrices=False)
    share = np.cumsum(s**2) / max(float(np.sum(s**2)), 1e-30)
    r = int(np.searchsorted(share, energy) + 1)
    return np.ascontiguousarray(vt[:r].T, dtype=np.float32)


def anchor(codes: np.ndarray, neutral_code: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """codes (m, d) -> (m, d) float32: neutral_code (d,) + P (codes − neutral_code), P = basis basisᵀ."""
    delta = np.asarray(codes, np.float32) - neutral_code
    return (neutral_code + (delta @ basis) @ basis.T).astype(np.float32)
