"""The generated whole head around the builtin face: closed, joined, rigged."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from magicmirror.errors import InputError
from magicmirror.facemodel.head import HEAD_AZIMUTHS, build_head, face_loops
from magicmirror.facemodel.library import load_builtin
from magicmirror.texture.raster import rasterize
from magicmirror.texture.render import orbit_camera


@pytest.fixture(scope="module")
def model():
    return load_builtin()


@pytest.fixture(scope="module")
def head(model):
    return build_head(model.neutral, model.triangles)


def _delta(model, name):
    return model.expression_modes[list(model.expression_names).index(name)].astype(np.float64)


def test_head_mesh_is_closed_and_keeps_the_face(model, head):
    part = head.part("head")
    mesh = trimesh.Trimesh(part.vertices, part.triangles, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    np.testing.assert_allclose(part.vertices[:468], model.neutral, atol=1e-6)
    np.testing.assert_array_equal(part.triangles[:len(model.triangles)], model.triangles)
    assert [p.name for p in head.parts] == ["head", "eye_L", "eye_R", "teeth", "tongue"]
    extent = part.vertices.max(axis=0) - part.vertices.min(axis=0)
    assert 14 < extent[0] < 19 and 25 < extent[1] < 35 and 18 < extent[2] < 24  # cm, adult head + neck


def _holes(mask: np.ndarray) -> int:
    import cv2

    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros(mask.shape, np.uint8)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return int(((filled > 0) & ~mask).sum())


@pytest.mark.parametrize("weights", [{}, {"jawOpen": 1.0}])
def test_no_background_inside_the_outline(model, head, weights):
    face = model.neutral.astype(np.float64) + sum((w * _delta(model, k) for k, w in weights.items()), 0.0)
    parts = [p.vertices + p.follow(face - model.neutral) for p in head.parts]
    offsets = np.cumsum([0] + [len(v) for v in parts[:-1]])
    vertices = np.concatenate(parts)
    triangles = np.concatenate([p.triangles + o for p, o in zip(head.parts, offsets, strict=True)])
    for yaw in range(0, 360, 30):
        for pitch in (-30, 0, 30):
            cam = orbit_camera(vertices, yaw, 128, pitch)
            pix, z = cam.project(vertices)
            mask = rasterize(pix, triangles, 128, 128, depth=z).mask
            assert _holes(mask) == 0, (yaw, pitch)


def test_follow_map_is_exact_on_the_face_and_smooth_across_the_join(model, head):
    part = head.part("head")
    jaw = _delta(model, "jawOpen")
    moved = part.follow(jaw)
    np.testing.assert_allclose(moved[:468], jaw, atol=1e-9)
    assert np.all(part.follow_weight.sum(axis=1) <= 1.0 + 1e-6)
    assert np.abs(moved[head.still]).max() == 0.0  # the neck cut stays
    # the first head ring moves like the outline it grows from (no tearing at the join)
    outline = face_loops(model.neutral, model.triangles).outline
    ring1 = part.vertices[468:468 + HEAD_AZIMUTHS]
    nearest = outline[np.argmin(np.linalg.norm(ring1[:, None] - model.neutral[outline][None], axis=-1), axis=1)]
    gap = np.linalg.norm(moved[468:468 + HEAD_AZIMUTHS] - jaw[nearest], axis=1)
    assert gap.max() < 0.35 * np.linalg.norm(jaw[outline], axis=1).max()


def test_eyes_turn_and_sit_behind_the_lids(model, head):
    loops = face_loops(model.neutral, model.triangles)
    for name, loop, side in (("eye_L", loops.eye_l, 1), ("eye_R", loops.eye_r, -1)):
        eye = head.part(name)
        centre = eye.vertices.mean(axis=0)
        assert np.linalg.norm(model.neutral[loop] - centre, axis=1).min() > head.eye_radius
        front = int(np.argmax(eye.vertices[:, 2]))
        a = eye.vertices[front] - centre
        b = a + eye.targets["eyeLookOut" + name[-2:]][front]
        angle = np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
        assert angle >= 20 and np.sign(b[0] - a[0]) == side


def test_jaw_moves_the_lower_teeth_and_tongue_out_moves_the_tongue(model, head):
    teeth, tongue = head.part("teeth"), head.part("tongue")
    moved = teeth.follow(_delta(model, "jawOpen"))
    half = len(teeth.vertices) // 2
    # the upper teeth follow the upper lip (which jawOpen barely lifts), the lower ones the jaw
    assert moved[half:, 1].mean() < moved[:half, 1].mean() - 0.4
    tip = int(np.argmax(tongue.vertices[:, 2]))
    assert tongue.targets["tongueOut"][tip, 2] > 1.0


def test_a_face_without_holes_is_refused():
    grid = trimesh.creation.box()
    with pytest.raises(InputError, match="boundary loops"):
        face_loops(np.asarray(grid.vertices), np.asarray(grid.faces))


def test_teeth_sit_back_from_the_lips_line_at_rest(model, head):
    # A mouth parted at rest shows the dark cavity, not a row of bright teeth: both biting edges
    # keep clear of the lips' mean height, and the teeth are ivory, not white.
    from magicmirror.facemodel.head_parts import TEETH

    stomion = model.neutral[face_loops(model.neutral, model.triangles).mouth, 1].mean()
    teeth = head.part("teeth")
    half = len(teeth.vertices) // 2
    assert teeth.vertices[:half, 1].min() > stomion + 0.1
    assert teeth.vertices[half:, 1].max() < stomion - 0.1
    assert TEETH.max() <= 225
