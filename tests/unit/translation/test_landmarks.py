import numpy as np
import pytest

from magicmirror.settings import get_settings
from magicmirror.translation import landmarks as lm


def test_regular_polygon_angles():
    pts = np.zeros((468, 3))
    for ring in lm.POLYGONS:
        t = 2 * np.pi * np.arange(len(ring)) / len(ring)
        pts[list(ring)] = np.c_[np.cos(t), np.sin(t), np.zeros_like(t)]
    theta = lm.polygon_angles(pts)
    sizes = [len(r) for r in lm.POLYGONS]
    expected = np.concatenate([np.full(n, (n - 2) * np.pi / n) for n in sizes])
    np.testing.assert_allclose(theta, expected, atol=1e-6)


def test_torch_angles_match_numpy():
    torch = pytest.importorskip("torch")
    from magicmirror.translation.losses import polygon_angles
    pts = np.random.default_rng(0).normal(size=(2, 468, 3))
    np.testing.assert_allclose(polygon_angles(torch.as_tensor(pts)).numpy(), lm.polygon_angles(pts), atol=1e-6)


def test_rings_follow_mediapipe_contours():
    import runpy

    from magicmirror.errors import ModelFilesMissing
    try:
        from magicmirror.assets import model_path
        ns = runpy.run_path(str(model_path("face_mesh_connections.py", get_settings().model_dir)))
    except ModelFilesMissing:
        pytest.skip("face_mesh_connections.py not cached (make models)")
    for ring, name in ((lm.LEFT_EYE, "FACEMESH_LEFT_EYE"), (lm.RIGHT_EYE, "FACEMESH_RIGHT_EYE")):
        edges = {frozenset(e) for e in ns[name]}
        assert {frozenset((a, b)) for a, b in zip(ring, ring[1:] + ring[:1], strict=True)} == edges
    lips = {frozenset(e) for e in ns["FACEMESH_LIPS"]}
    for ring in (lm.OUTER_LIPS, lm.INNER_LIPS):
        assert {frozenset((a, b)) for a, b in zip(ring, ring[1:] + ring[:1], strict=True)} <= lips
