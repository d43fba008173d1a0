"""Blendshape models for the tracker tests: the builtin pack's (neutral b0, its 53 expression modes),
and a stand-in made from ICT-FaceKit Light (../shared) with 468 face vertices as landmarks."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.facemodel.blendshapes import BlendshapeModel
from tests.conftest import SHARED

ICT = SHARED / "models" / "ict-facekit-light" / "ict_facekit_light.npz"


def ict_standin_model(seed: int = 0) -> BlendshapeModel:
    """ICT face region (9,409 vertices) with 468 front-facing vertices as the landmark set; slots
    33 and 263 (MediaPipe's outer eye corners, which define the IOD) hold ICT's eye corners."""
    with np.load(ICT) as d:
        n = int(d["region_ranges"][0, 1])
        b0, deltas, tri = d["neutral"][:n], d["expression_modes"][:, :n], d["triangles"]
        names, lm68 = tuple(str(s) for s in d["expression_names"]), d["landmarks_multipie68"]
    tri = tri[(tri < n).all(axis=1)].astype(np.int32)
    rng = np.random.default_rng(seed)
    front = np.flatnonzero((b0[:, 2] > np.percentile(b0[:, 2], 35)) & (np.abs(b0[:, 0]) < 7))
    verts = rng.choice(front, size=468, replace=False)
    verts[33], verts[263] = lm68[36], lm68[45]
    owner = np.full(n, -1)
    owner[tri[:, 0]] = np.arange(len(tri))
    for c in (1, 2):
        miss = owner[tri[:, c]] < 0
        owner[tri[miss, c]] = np.flatnonzero(miss)
    lt = owner[verts].astype(np.int32)
    bary = (tri[lt] == verts[:, None]).astype(np.float32)
    return BlendshapeModel(b0, deltas, names, tri, lt, bary, np.ones(n, np.float32), "ict-standin")


@pytest.fixture(scope="session")
def model() -> BlendshapeModel:
    from magicmirror.facemodel import load_builtin
    from magicmirror.tracking.calibration import blendshapes_from_face_model

    return blendshapes_from_face_model(load_builtin())


@pytest.fixture(scope="session")
def ict_model() -> BlendshapeModel:
    if not ICT.is_file():
        pytest.skip(f"no ICT-FaceKit at {ICT}")
    return ict_standin_model()
