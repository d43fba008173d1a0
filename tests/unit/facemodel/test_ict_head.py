"""The ICT pack's own whole head (facemodel.ict_head), from ../shared's ICT-FaceKit Light (skipped
when absent): ICT's regions joined to the face, the parts that move, and a follow map that keeps
the join."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from magicmirror.facemodel.arkit import NAMES
from magicmirror.facemodel.head_parts import LOOK_OUT_DEG
from magicmirror.facemodel.library import IctFiles, load_face_model, load_ict_head
from magicmirror.settings import get_settings


@pytest.fixture(scope="module")
def ict(tmp_path_factory):
    src = get_settings().ict_path
    if not src.is_file():
        pytest.skip(f"ICT-FaceKit Light not found at {src} (../shared is absent)")
    files = IctFiles(source=src, pack=get_settings().ict_files().pack)
    cache = IctFiles(source=src, pack=tmp_path_factory.mktemp("packs") / "ict.npz")
    return load_face_model("ict", files), load_ict_head(cache)


@pytest.fixture(scope="module")
def head(ict):
    from magicmirror.facemodel.ict_head import build_ict_head

    model, source = ict
    face = model.shape(identity=np.linspace(-1.0, 1.0, model.identity_modes.shape[0]) * 0.8)
    return face, build_ict_head(face, model, source, model.landmark_vertices(face))


def test_parts_are_icts_own_regions(head, ict):
    face, h = head
    model, source = ict
    assert [p.name for p in h.parts] == ["head", "eye_L", "eye_R", "teeth", "tongue"]
    part = h.part("head")
    np.testing.assert_allclose(part.vertices[:model.n_vertices], face)  # the face stays as it is
    np.testing.assert_array_equal(part.triangles[:len(model.triangles)], model.triangles)
    mesh = trimesh.Trimesh(part.vertices, part.triangles, process=False)
    assert mesh.is_winding_consistent and len(mesh.split(only_watertight=False)) == 1
    assert h.still.sum() == len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))  # the neck cut
    assert part.vertices[h.still, 1].max() < h.chin_y - 5.0
    assert len(part.vertices) == model.n_vertices + len(np.unique(source.head_triangles[source.head_triangles
                                                                                        >= source.n_face]))
    # the eyeballs sit behind their eye openings, left on +X
    assert h.eye_centres[0, 0] > 2.0 and h.eye_centres[1, 0] < -2.0
    assert 1.0 < h.eye_radius < 2.0


def test_the_parts_move_like_icts(head, ict):
    face, h = head
    model, _ = ict
    eye = h.part("eye_L")
    centre = h.eye_centres[0]
    front = int(np.argmax(eye.vertices[:, 2]))
    a = eye.vertices[front] - centre
    b = a + eye.targets["eyeLookOut_L"][front]
    angle = np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
    assert angle == pytest.approx(LOOK_OUT_DEG, abs=0.5) and b[0] > a[0]  # outward
    teeth = h.part("teeth")
    jaw = NAMES.index("jawOpen")
    moved = teeth.follow(model.expression_modes[jaw]) + teeth.targets["jawOpen"]
    drop = -moved[:, 1]
    assert drop.max() > 1.0 and np.percentile(drop, 25) < 0.05  # the lower teeth open, the upper stay
    assert set(teeth.targets) <= {"jawOpen", "jawLeft", "jawRight", "jawForward", "mouthClose"}
    tongue = h.part("tongue")
    assert tongue.targets["tongueOut"][:, 2].max() > 1.0
    # the head's own jawOpen opens the mouth socket with the jaw, and none of its targets moves the face
    assert np.abs(h.part("head").targets["jawOpen"][:model.n_vertices]).max() == 0.0


def test_fit_mask_leaves_the_face_join_and_sockets(head, ict):
    _, h = head
    model, source = ict
    mask = h.movable()
    assert not mask[:model.n_vertices].any() and not (mask & h.still).any()
    sockets = np.unique(h.part("head").triangles[len(model.triangles):][source.head_socket])
    assert not mask[sockets].any() and mask.sum() > 500
