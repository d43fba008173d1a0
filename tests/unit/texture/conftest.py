"""Synthetic scenes for the texture tests: the builtin 468-vertex face with a known texture,
rendered from known cameras by the package's renderer."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.texture.render import orbit_camera, render


@pytest.fixture(scope="session")
def face_mesh():
    """(vertices (n, 3) cm, triangles, uv, triangle_uv) of the builtin pack's neutral face."""
    from magicmirror.facemodel.library import load_face_model

    model = load_face_model("builtin")
    return model.neutral.astype(np.float64), model.triangles, model.uv, model.triangle_uv


@pytest.fixture(scope="session")
def known_texture(astronaut):
    """(256, 256, 3) uint8: the texture the synthetic views are rendered with."""
    return cv2.resize(astronaut, (256, 256), interpolation=cv2.INTER_AREA)


@pytest.fixture(scope="session")
def synthetic_views(face_mesh, known_texture):
    """Three unshaded renders (front, 35 degrees either side) and their cameras."""
    v, t, uv, tuv = face_mesh
    cameras = [orbit_camera(v, yaw, size=384) for yaw in (0.0, 35.0, -35.0)]
    images = [render(v, t, uv, tuv, known_texture, c, shading=False)[0] for c in cameras]
    return images, cameras
