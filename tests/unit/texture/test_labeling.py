import itertools

import numpy as np

from magicmirror.texture.labeling import (
    DATA_WEIGHT,
    best_view_labels,
    graph_cut_labels,
    grid_edges,
    seam_energy,
)


def _energy(labels, colour, score, visible):
    cost = DATA_WEIGHT * np.where(visible, 2.0 - score, 1e3)
    v, h, w = score.shape
    data = sum(cost[labels[y, x], y, x] for y in range(h) for x in range(w))
    return data + seam_energy(labels, colour)


def test_alpha_expansion_is_within_twice_the_brute_force_optimum():
    rng = np.random.default_rng(1)
    v, h, w = 3, 3, 3
    colour = rng.random((v, h, w, 3))
    score = rng.uniform(0.5, 2.0, (v, h, w))
    visible = np.ones((v, h, w), bool)
    best = min(_energy(np.array(lab).reshape(h, w), colour, score, visible)
               for lab in itertools.product(range(v), repeat=h * w))
    got = _energy(graph_cut_labels(colour, score, visible).astype(int), colour, score, visible)
    start = _energy(best_view_labels(score, visible).astype(int), colour, score, visible)
    assert best - 1e-9 <= got <= 2 * best
    assert got <= start + 1e-9


def test_graph_cut_moves_the_seam_off_disagreeing_texels():
    # Two views agree on the left half and disagree on the right; data prefers a zig-zag.
    h, w = 16, 16
    colour = np.zeros((2, h, w, 3))
    colour[1, :, w // 2:] = 1.0
    score = np.full((2, h, w), 1.5)
    score[0, ::2] += 0.05
    score[1, 1::2] += 0.05
    visible = np.ones((2, h, w), bool)
    bv = best_view_labels(score, visible)
    gc = graph_cut_labels(colour, score, visible)
    assert seam_energy(gc, colour) < 0.3 * seam_energy(bv, colour)
    assert len(np.unique(gc[:, w // 2:])) == 1   # no seam where the views disagree


def test_invisible_labels_are_never_chosen_and_unseen_texels_stay_minus_one():
    rng = np.random.default_rng(2)
    colour = rng.random((3, 8, 8, 3))
    score = rng.uniform(0, 2, (3, 8, 8))
    visible = rng.random((3, 8, 8)) > 0.4
    visible[:, 0, 0] = False
    labels = graph_cut_labels(colour, score, visible)
    assert labels[0, 0] == -1
    seen = labels >= 0
    assert np.take_along_axis(visible, np.maximum(labels, 0)[None].astype(int), 0)[0][seen].all()
    assert (seen == visible.any(axis=0)).all()


def test_grid_edges_counts_four_neighbours():
    p, q = grid_edges(np.ones((3, 4), bool))
    assert len(p) == 3 * 3 + 2 * 4
    assert ((q - p == 1) | (q - p == 4)).all()
