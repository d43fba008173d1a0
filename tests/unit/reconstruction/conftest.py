"""Synthetic scenes for the reconstruction tests: the builtin pack seen by known cameras."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from magicmirror.facemodel.library import load_builtin
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.reconstruction.coarse_fit import FRONTAL, intrinsics


@pytest.fixture(scope="session")
def builtin():
    return load_builtin()


def make_cameras(yaws_deg, focal_factor=1.3, size=(640, 640), distance=45.0, pitch_deg=0.0):
    """Cameras looking at the model origin from `distance` cm, head turned by each yaw (degrees)."""
    cams = []
    for yaw in yaws_deg:
        R = FRONTAL @ Rotation.from_euler("YX", [yaw, pitch_deg], degrees=True).as_matrix()
        cams.append(ViewCamera(intrinsics(focal_factor, *size), R, np.array([0.3, -0.5, distance]), *size))
    return cams


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


@pytest.fixture(scope="session")
def cameras():
    """make_cameras(yaws_deg, ...) as a fixture (test folders are not packages)."""
    return make_cameras
