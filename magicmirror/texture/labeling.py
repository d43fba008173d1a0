"""Which view each texel takes its colour from: an MRF over texels solved by alpha-expansion.

Energy (paper Sec. 4.3): E(l) = 1.2 * sum_p cost_p(l_p) + sum_(p,q) D(p, q, I_lp, I_lq), with
Eq. 4's seam cost D(p, q, I_i, I_j) = |I_i(p) - I_j(p)| + |I_i(q) - I_j(q)| (RGB in [0, 1]) over
4-neighbours and Eq. 5's view-angle term D(u, I_i) = 2 - |n_i(u) - d_i|, which grows as the
view ray aligns with the normal; as a cost we minimise 2 - D = |n - d| (the same minimiser up to
a per-texel constant). D is a metric in the label pair at every edge (a sum of norms of
differences), so alpha-expansion (Boykov, Veksler, Zabih) applies; each move is one max-flow
(PyMaxflow). Labels are view indices, -1 for texels no view sees.
"""

from __future__ import annotations

import maxflow
import numpy as np

DATA_WEIGHT = 1.2
_FORBIDDEN = 1e3  # cost of a label at a texel its view does not see


def grid_edges(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """4-neighbour pairs (p, q) of true cells of an (h, w) mask, as flat indices, each pair once."""
    h, w = mask.shape
    idx = np.arange(h * w).reshape(h, w)
    right = mask[:, :-1] & mask[:, 1:]
    down = mask[:-1, :] & mask[1:, :]
    p = np.concatenate([idx[:, :-1][right], idx[:-1, :][down]])
    q = np.concatenate([idx[:, 1:][right], idx[1:, :][down]])
    return p, q


def best_view_labels(score: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """(h, w) int16: per texel the visible view with the largest Eq. 5 score, -1 where none sees it.

    score, visible: (v, h, w).
    """
    s = np.where(visible, score, -np.inf)
    labels = np.argmax(s, axis=0).astype(np.int16)
    labels[~visible.any(axis=0)] = -1
    return labels


def seam_energy(labels: np.ndarray, colour: np.ndarray) -> float:
    """Eq. 4 summed over 4-neighbour texels with different labels (both seen).

    labels (h, w) int; colour (v, h, w, 3) float in [0, 1].
    """
    p, q = grid_edges(labels >= 0)
    flat_l = labels.ravel()
    cut = flat_l[p] != flat_l[q]
    return float(_pair_cost(colour.reshape(colour.shape[0], -1, 3), flat_l[p[cut]], flat_l[q[cut]],
                            p[cut], q[cut]).sum())


def _pair_cost(colour: np.ndarray, la: np.ndarray, lb: np.ndarray, p: np.ndarray,
               q: np.ndarray) -> np.ndarray:
    """Eq. 4 per edge: colour (v, n, 3) float, labels la/lb (k,), node indices p/q (k,) -> (k,)."""
    dp = np.linalg.norm(colour[la, p] - colour[lb, p], axis=1)
    dq = np.linalg.norm(colour[la, q] - colour[lb, q], axis=1)
    return dp + dq


def graph_cut_labels(colour: np.ndarray, score: np.ndarray, visible: np.ndarray,
                     weight: float = DATA_WEIGHT, cycles: int = 3) -> np.ndarray:
    """(h, w) int16 labels minimising weight * Eq. 5 cost + Eq. 4 by alpha-expansion.

    colour (v, h, w, 3) float in [0, 1]; score (v, h, w) Eq. 5 in [0, 2]; visible (v, h, w) bool.
    Starts from the best-view labeling; stops when a whole cycle over the labels gains nothing.
    """
    n_views, h, w = score.shape
    labels = best_view_labels(score, visible)
    seen = labels >= 0
    nodes = np.flatnonzero(seen.ravel())
    if nodes.size == 0 or n_views == 1:
        return labels
    lookup = np.full(h * w, -1, np.int64)
    lookup[nodes] = np.arange(nodes.size)
    p, q = (lookup[e] for e in grid_edges(seen))
    dist = _view_distances(colour.reshape(n_views, -1, 3)[:, nodes])
    cost = weight * np.where(visible, 2.0 - score, _FORBIDDEN).reshape(n_views, -1)[:, nodes]
    cur = labels.ravel()[nodes].astype(np.int64)
    energy = _energy(cur, cost, dist, p, q)
    for _ in range(cycles):
        improved = False
        for alpha in range(n_views):
            cand = _expand(cur, alpha, cost, dist, p, q)
            e = _energy(cand, cost, dist, p, q)
            if e < energy - 1e-9:
                cur, energy, improved = cand, e, True
        if not improved:
            break
    out = np.full(h * w, -1, np.int16)
    out[nodes] = cur
    return out.reshape(h, w)


def _view_distances(colour: np.ndarray) -> np.ndarray:
    """(v, v, n) |I_a - I_b| per node for every two views of colour (v, n, 3): Eq. 4's terms depend on
    the node and the label pair only, so the graph cut looks them up instead of recomputing them."""
    return np.stack([np.linalg.norm(colour[a][None] - colour, axis=2) for a in range(len(colour))])


def _table_pair_cost(dist: np.ndarray, la: np.ndarray, lb: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Eq. 4 per edge (as _pair_cost) from the _view_distances table (v, v, n)."""
    return dist[la, lb, p] + dist[la, lb, q]


def _energy(lab, cost, dist, p, q) -> float:
    data = cost[lab, np.arange(lab.size)].sum()
    cut = lab[p] != lab[q]
    return float(data + _table_pair_cost(dist, lab[p[cut]], lab[q[cut]], p[cut], q[cut]).sum())


def _expand(cur, alpha, cost, dist, p, q) -> np.ndarray:
    """One alpha-expansion move: every node keeps its label (x = 0) or takes alpha (x = 1)."""
    n = cur.size
    idx = np.arange(n)
    c0 = cost[cur, idx].copy()
    c1 = cost[alpha, idx].copy()
    a_lab = np.full(p.size, alpha)
    e00 = _table_pair_cost(dist, cur[p], cur[q], p, q)
    e01 = _table_pair_cost(dist, cur[p], a_lab, p, q)
    e10 = _table_pair_cost(dist, a_lab, cur[q], p, q)
    # E(x_p, x_q) = e00 + (e10 - e00) x_p + (0 - e10) x_q + (e01 + e10 - e00) (1 - x_p) x_q
    np.add.at(c1, p, e10 - e00)
    np.add.at(c1, q, -e10)
    lo = np.minimum(c0, c1)
    g = maxflow.Graph[float](n, p.size)
    ids = g.add_nodes(n)
    g.add_edges(ids[p], ids[q], np.maximum(e01 + e10 - e00, 0.0), np.zeros(p.size))
    g.add_grid_tedges(ids, c1 - lo, c0 - lo)
    g.maxflow()
    take = g.get_grid_segments(ids)
    return np.where(take & (cur != alpha), alpha, cur)
