"""Poisson integration of the chosen views' gradients into a template texture (paper Sec. 4.3, [52]).

Unknown: the texture u over the domain (texels the mesh covers). Minimised:
    sum_(p,q) (u_q - u_p - g_pq)^2 + sum_p lam (u_p - f_p)^2
with g the gradient of the view chosen on both sides (the mean of the two views' gradients across
a seam, the template's zero gradient next to unseen texels) and f the chosen colour (the template
colour where unseen). The small screening weight lam only pins the overall level: colour offsets
between views spread over ~1/sqrt(lam) texels, so seams vanish and unseen regions are filled
smoothly from their borders. Solved in two levels: a direct sparse solve on a coarse grid, its
correction upsampled per label region, then Jacobi-preconditioned conjugate gradients.
"""

from __future__ import annotations

import cv2
import numpy as np
import scipy.ndimage as ndi
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from magicmirror.texture.labeling import grid_edges

SCREEN = 2e-4          # lam at the finest level
DIRECT_MAX = 60_000    # unknowns solved directly
CG_ITERATIONS = 12   # seam residual within 6% of the converged solve (facegeo_S1_lab, 1024)


def _system(colour, labels, domain, template, lam):
    """Sparse normal equations A u = b over the domain texels; returns (A, b, f, nodes)."""
    v, h, w, _ = colour.shape
    nodes = np.flatnonzero(domain.ravel())
    lookup = np.full(h * w, -1, np.int64)
    lookup[nodes] = np.arange(nodes.size)
    p, q = grid_edges(domain)
    col = colour.reshape(v, -1, 3)
    lab = labels.ravel().astype(np.int64)
    lp, lq = lab[p], lab[q]
    composite = col[np.maximum(lab, 0), np.arange(h * w)]
    g = composite[q] - composite[p]
    seam = (lp != lq) & (lp >= 0) & (lq >= 0)
    a, b, ps, qs = lp[seam], lq[seam], p[seam], q[seam]
    g[seam] = 0.5 * ((col[a, qs] - col[a, ps]) + (col[b, qs] - col[b, ps]))
    g[(lp < 0) | (lq < 0)] = 0.0
    f = np.where((lab[nodes] >= 0)[:, None], composite[nodes], template[None, :])
    i, j = lookup[p], lookup[q]
    m = nodes.size
    degree = np.bincount(i, minlength=m) + np.bincount(j, minlength=m)
    A = sp.csr_matrix((np.r_[-np.ones(2 * i.size), degree + lam].astype(np.float32),
                       (np.r_[i, j, np.arange(m)], np.r_[j, i, np.arange(m)])), shape=(m, m))
    # rhs = incidence^T g + lam f: each edge pushes +g into q and -g into p.
    rhs = np.stack([np.bincount(j, g[:, c], m) - np.bincount(i, g[:, c], m) for c in range(3)], axis=1)
    rhs = (rhs + lam * f).astype(np.float32)
    return A, rhs, f.astype(np.float32), nodes


def _pcg(A, b, x, iterations):
    """Jacobi-preconditioned conjugate gradients on (n, k) right-hand sides at once (in place)."""
    inv_d = (1.0 / A.diagonal())[:, None].astype(x.dtype)
    r = b - A @ x
    z = inv_d * r
    d = z.copy()
    rz = np.einsum("nk,nk->k", r, z)
    ad = np.empty_like(x)
    for _ in range(iterations):
        ad[:] = A @ d
        step = rz / np.maximum(np.einsum("nk,nk->k", d, ad), 1e-30)
        x += step * d
        r -= step * ad
        np.multiply(inv_d, r, out=z)
        rz_new = np.einsum("nk,nk->k", r, z)
        d *= rz_new / np.maximum(rz, 1e-30)
        d += z
        rz = rz_new
    return x


def _coarsen(colour, labels, domain, factor):
    """The problem on a grid `factor` times coarser: block means of the views, block-centre labels."""
    start = factor // 2
    coarse_labels = labels[start::factor, start::factor]
    hc, wc = coarse_labels.shape
    small = np.stack([cv2.resize(c, (wc, hc), interpolation=cv2.INTER_AREA) for c in colour])
    return small, coarse_labels, domain[start::factor, start::factor]


def _solve(colour, labels, domain, template, lam):
    """(h, w, 3) solution on the domain (zeros elsewhere) and the chosen colours f as an image.

    Small problems are solved directly; larger ones get their initial guess from the same problem
    on a grid coarse enough to be solved directly, then conjugate-gradient iterations."""
    h, w = labels.shape
    A, rhs, f, nodes = _system(colour, labels, domain, template, lam)
    f_img = np.zeros((h * w, 3), np.float32)
    f_img[nodes] = f
    if nodes.size <= DIRECT_MAX:
        # A is symmetric positive definite (a screened grid Laplacian): symmetric ordering, no pivot search
        lu = spla.splu(A.tocsc().astype(np.float64), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        x = lu.solve(rhs.astype(np.float64))
    else:
        factor = 2
        while nodes.size / factor**2 > DIRECT_MAX:
            factor *= 2
        small, coarse_labels, coarse_domain = _coarsen(colour, labels, domain, factor)
        cu, cf = _solve(small, coarse_labels, coarse_domain, template, factor**2 * lam)
        delta = _upsample_correction(cu - cf, coarse_labels, coarse_domain, labels)
        x = _pcg(A, rhs, f + delta.reshape(-1, 3)[nodes], CG_ITERATIONS)
    out = np.zeros((h * w, 3), np.float32)
    out[nodes] = x
    return out.reshape(h, w, 3), f_img.reshape(h, w, 3)


def _upsample_correction(delta: np.ndarray, coarse_labels: np.ndarray, coarse_domain: np.ndarray,
                         labels: np.ndarray) -> np.ndarray:
    """Bilinear upsampling of the coarse correction u - f, separately per label region.

    The correction jumps across seams (by the colour offset between the two views), so each
    label's field is extended past its region and interpolated on its own; labels come from a
    coarse labeling, so seams lie on block borders at every level and the jumps stay sharp.
    """
    h, w = labels.shape
    out = np.zeros((h, w, 3), np.float32)
    delta = delta.astype(np.float32)
    for label in np.unique(labels):
        own = coarse_domain & (coarse_labels == label)
        field = _extend(delta, own if own.any() else coarse_domain)
        up = cv2.resize(field, (w, h), interpolation=cv2.INTER_LINEAR)
        sel = labels == label
        out[sel] = up[sel]
    return out


def _extend(image: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Copy the nearest valid texel's value into every invalid one (texture gutters)."""
    if valid.all() or not valid.any():
        return image
    _, (iy, ix) = ndi.distance_transform_edt(~valid, return_indices=True)
    return image[iy, ix]


def poisson_fuse(colour: np.ndarray, labels: np.ndarray, domain: np.ndarray,
                 template: np.ndarray, lam: float = SCREEN) -> np.ndarray:
    """Fuse the labelled views into one texture.

    colour (v, h, w, 3) float32 in [0, 1], each view in UV space; labels (h, w) int, -1 unseen;
    domain (h, w) bool texels to solve for; template (3,) float colour for unseen texels.
    Returns (h, w, 3) float32 in [0, 1], extended past the domain into the gutters.
    """
    template = np.asarray(template, np.float64)
    labels = np.where(domain, labels, -1)
    u, _ = _solve(colour.astype(np.float32), labels, domain, template, lam)
    return np.clip(_extend(u.astype(np.float32), domain), 0.0, 1.0)
