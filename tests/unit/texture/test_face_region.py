import numpy as np

from magicmirror.texture.face_region import frontal_face_triangles


def _grid(z, n=8):
    y, x = np.mgrid[0:n + 1, 0:n + 1].astype(float)
    v = np.stack([x.ravel() - n / 2, y.ravel() - n / 2, np.full(x.size, z)], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return v, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def test_hidden_layer_is_excluded_and_the_oval_limits_the_region():
    front, tf = _grid(1.0)
    back, tb = _grid(-1.0)
    vertices = np.concatenate([front, back])
    triangles = np.concatenate([tf, tb + len(front)])
    sel = frontal_face_triangles(vertices, triangles, resolution=128)
    assert sel[: len(tf)].all() and not sel[len(tf):].any()
    oval = np.array([[-2.0, -2, 1], [2, -2, 1], [2, 2, 1], [-2, 2, 1]])
    inner = frontal_face_triangles(vertices, triangles, oval, resolution=128)
    centres = vertices[triangles[: len(tf)]].mean(axis=1)
    inside = (np.abs(centres[:, :2]) < 1.5).all(axis=1)
    far = (np.abs(centres[:, :2]) > 3.2).any(axis=1)
    assert inner[: len(tf)][inside].all() and not inner[: len(tf)][far].any()
    assert not inner[len(tf):].any()
