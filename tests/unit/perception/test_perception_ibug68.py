"""The 468 -> iBUG-68 map: its form, its fitting on exact data, and its accuracy on ground truth."""

from __future__ import annotations

import numpy as np

from magicmirror.perception.ibug68 import (
    IBUG68_FROM_MESH,
    IBUG68_OFFSETS,
    fit_ibug68,
    ibug68_points,
    roll_frame,
)
from magicmirror.perception.topology import MESH_MIRROR


def test_map_form():
    idx = np.asarray(IBUG68_FROM_MESH)
    assert idx.shape == (68,) and idx.min() >= 0 and idx.max() < 468
    assert len(set(idx.tolist())) == 68
    assert IBUG68_OFFSETS.shape == (68, 2) and np.abs(IBUG68_OFFSETS).max() < 0.15
    assert idx[8] == 152, "chin"
    assert idx[30] in (1, 4), "nose tip"


def test_mesh_mirror_is_an_involution_with_the_known_pairs():
    assert (MESH_MIRROR[MESH_MIRROR] == np.arange(468)).all()
    for a, b in ((33, 263), (133, 362), (61, 291), (234, 454)):
        assert MESH_MIRROR[a] == b
    for midline in (1, 4, 152, 10):
        assert MESH_MIRROR[midline] == midline


def test_ibug68_points_follow_the_roll_frame():
    rng = np.random.default_rng(0)
    lm = rng.uniform(0, 100, (468, 3))
    lm[33, :2], lm[263, :2] = [10, 10], [10, 50]  # face x axis points down the image
    offsets = np.zeros((68, 2))
    offsets[0] = [0.5, 0.25]
    pts = ibug68_points(lm, offsets)
    np.testing.assert_allclose(pts[1:], lm[list(IBUG68_FROM_MESH[1:]), :2], rtol=1e-6)
    # scale 40 px; face x = image +y, face y = image -x
    np.testing.assert_allclose(pts[0], lm[IBUG68_FROM_MESH[0], :2] + [-10, 20], rtol=1e-6)


def test_fit_recovers_a_planted_map():
    rng = np.random.default_rng(1)
    index = rng.choice(468, 68, replace=False)
    offsets = rng.uniform(-0.02, 0.02, (68, 2))
    meshes, annotations = [], []
    for _ in range(5):
        lm = rng.uniform(0, 300, (468, 2))
        lm[33], lm[263] = [100, 100], [100 + rng.uniform(40, 80), 100 + rng.uniform(-10, 10)]
        gt = ibug68_points(lm, offsets, index)
        meshes.append(lm)
        annotations.append(gt)
    got_index, got_offsets = fit_ibug68(meshes, annotations)
    np.testing.assert_array_equal(got_index, index)
    np.testing.assert_allclose(got_offsets, offsets, atol=1e-5)
    axes, scale = roll_frame(meshes[0])
    np.testing.assert_allclose(axes @ axes.T, np.eye(2), atol=1e-12)


def test_ground_truth_error_within_six_percent(landmarker, faces_dir):
    """Acceptance: mean 68-point error / inter-ocular distance on the 300-W and 300-VW .pts faces,
    each scored with the map refitted without its own sequence, is at most 6%."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[3]))  # the repo root holds bench/
    from bench.perception_accuracy import leave_one_out, load_groundtruth, match_faces

    samples = load_groundtruth(faces_dir / "groundtruth")
    matched = match_faces(samples, landmarker)
    found = [(s, lm) for s, lm in matched if lm is not None]
    assert all(lm is not None for s, lm in matched if s.dataset in ("300w", "300vw")), "missed a face"
    loo = leave_one_out(found)
    assert len(loo) >= 6
    assert loo.mean() <= 0.06, f"NME/IOD {loo.mean():.4f}"
