"""Poisson integration of the chosen views' gradients into a template texture (paper Sec. 4.3, [52]).

Unknown: the texture u over the domain (texels the mesh covers). Minimised:
    sum_(p,q) (u_q - u_p - g_pq)^2 + sum_p lam (u_p - f_p)^2
with g the gradient of the view chosen on both sides (the mean of the two views' gradients across
a seam, the template's zero gradient next to unseen texels) and f the chosen colour (the template
colour where unseen). The small screening weight lam only pins the overall level: colour offsets
between views spread over ~1/sqrt(lam) texels, so seams vanish and unseen regions are filled
smoothly from their borders. Solved in two levels: a direct sparse solve on a coarse grid, its
correction upsampled per label region, then Jacobi-preconditioned conjugate gradients. The fine level
is matrix-free (compiled loops, _poisson_loops.pyx): A is the grid stencil, never assembled.
"""

from __future__ import annotations

import cv2
import numpy as np
import scipy.ndimage as ndi
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from magicmirror.texture._poisson_loops import neighbours, pcg, screened_rhs

SCREEN = 2e-4          # lam at the finest level
DIRECT_MAX = 60_000    # unknowns solved directly
CG_ITERATIONS = 12   # seam residual within 6% of the converged solve (facegeo_S1_lab, 1024)


def _system(colour, labels, domain, template, lam):
    """The screened Poisson problem over the domain texels as a 4-neighbour stencil: (nbr, diag, b, f, nodes).

    nbr (m, 4) int64 node index of the left, right, up and down neighbour (-1 outside the domain);
    diag (m,) float32 the diagonal of A (degree + lam; every off-diagonal entry is -1); b (m, 3) float32
    the right-hand side; f (m, 3) float32 the chosen colours; nodes (m,) flat texel indices."""
    v, h, w, _ = colour.shape
    nodes = np.flatnonzero(domain.ravel())
    nbr = neighbours(nodes, h, w)
    rhs, f = screened_rhs(np.ascontiguousarray(colour.reshape(v, -1, 3), np.float32), labels.ravel().astype(np.int64),
                          nodes, nbr, np.asarray(template, np.float64), float(lam))
    diag = ((nbr >= 0).sum(axis=1) + lam).astype(np.float32)
    return nbr, diag, rhs, f, nodes


def _sparse(nbr, diag):
    """A as a scipy CSR matrix (for the direct solve)."""
    m = nbr.shape[0]
    rows = np.repeat(np.arange(m), 4)
    cols = nbr.ravel()
    has = cols >= 0
    return sp.csr_matrix((np.r_[-np.ones(int(has.sum())), diag].astype(np.float32),
                          (np.r_[rows[has], np.arange(m)], np.r_[cols[has], np.arange(m)])), shape=(m, m))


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
    nbr, diag, rhs, f, nodes = _system(colour, labels, domain, template, lam)
    f_img = np.zeros((h * w, 3), np.float32)
    f_img[nodes] = f
    if nodes.size <= DIRECT_MAX:
        # A is symmetric positive definite (a screened grid Laplacian): symmetric ordering, no pivot search
        lu = spla.splu(_sparse(nbr, diag).tocsc().astype(np.float64), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        x = lu.solve(rhs.astype(np.float64))
    else:
        factor = 2
        while nodes.size / factor**2 > DIRECT_MAX:
            factor *= 2
        small, coarse_labels, coarse_domain = _coarsen(colour, labels, domain, factor)
        cu, cf = _solve(small, coarse_labels, coarse_domain, template, factor**2 * lam)
        delta = _upsample_correction(cu - cf, coarse_labels, coarse_domain, labels)
        x = f + delta.reshape(-1, 3)[nodes]
        pcg(nbr, diag, rhs, x, CG_ITERATIONS)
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
