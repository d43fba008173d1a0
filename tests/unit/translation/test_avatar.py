from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from magicmirror.cli.main import main
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes, save_blendshapes
from magicmirror.translation.avatar import caricature_avatar, read_weights_json


@pytest.fixture()
def avatar_dir(tiny_model, tmp_path):
    m = tiny_model
    rig = BlendshapeModel(b0=m.neutral + m.identity_modes[0], deltas=m.expression_modes, names=m.expression_names,
                          triangles=m.triangles, landmark_triangles=m.landmark_triangles,
                          landmark_barycentric=m.landmark_barycentric,
                          albedo=np.ones(m.n_vertices, np.float32), face_model=m.name)
    d = tmp_path / "avatar"
    d.mkdir()
    save_blendshapes(rig, d / "blendshapes.npz")
    return d


def test_caricature_avatar_translates_each_blendshape(avatar_dir, tiny_trained, parse_glb):
    _, _, weights = tiny_trained
    path = caricature_avatar(avatar_dir, weights_dir=weights)
    doc, _ = parse_glb(path.read_bytes())
    mesh = doc["meshes"][0]
    assert mesh["extras"]["targetNames"] == list(APPLE_NAMES)  # the rig's 6 shapes among Apple's 52
    assert len(mesh["primitives"][0]["targets"]) == 52


def test_caricature_avatar_without_weights_warns(avatar_dir, tmp_path):
    with pytest.warns(UserWarning):
        assert caricature_avatar(avatar_dir, weights_dir=tmp_path / "none") is None


def test_translate_writes_the_take_on_the_arkit_rig(avatar_dir, tiny_trained, tmp_path):
    """`magicmirror translate`: caricature.glb is the avatar's rig with Apple's 52 targets playing the
    take (weights, head rotation and translation), as /animation and the video job write it."""
    from magicmirror.formats import take as takes
    from magicmirror.formats.glb import FaceMesh, write_glb
    from magicmirror.formats.gltf_builder import parse_glb, read_accessor
    from magicmirror.formats.gltf_validation import validate_gltf, validator_available

    _, _, weights = tiny_trained
    rig = load_blendshapes(avatar_dir / "blendshapes.npz")
    write_glb(avatar_dir / "regular.glb", FaceMesh(rig.b0, rig.triangles, rig.deltas, rig.names), "regular")
    caricature_avatar(avatar_dir, weights_dir=weights)
    F = 7
    apple = np.zeros((F, 52))
    apple[:, APPLE_NAMES.index("browDownLeft")] = np.linspace(0, 1, F)
    apple[:, APPLE_NAMES.index("cheekPuff")] = 0.5
    yaw = Rotation.from_euler("y", np.linspace(-20, 20, F)[:, None], degrees=True).as_matrix()
    take = takes.Take(fps=25.0, times=np.arange(F) / 25.0, weights=apple, rotations=np.diag([1.0, -1, -1]) @ yaw,
                      translations=np.array([[t, 0.0, 50.0] for t in range(F)]), lost=np.zeros(F, bool))
    wj = takes.write_json(take, tmp_path / "weights.json")
    w, fps = read_weights_json(wj, ("browDown_L", "cheekPuff_L", "other"))
    assert fps == 25 and w.shape == (F, 3) and w[-1, 0] == 1.0 and np.all(w[:, 1] == 0.5) and np.all(w[:, 2] == 0)
    out = tmp_path / "out"
    assert main(["translate", "--avatar", str(avatar_dir), "--weights", str(wj), "--out", str(out),
                 "--model-weights", str(weights)]) == 0
    doc, binary = parse_glb((out / "caricature.glb").read_bytes())
    assert doc["meshes"][0]["extras"]["targetNames"] == list(APPLE_NAMES)
    anim = doc["animations"][-1]
    assert [c["target"]["path"] for c in anim["channels"]] == ["weights", "rotation", "translation"]
    np.testing.assert_allclose(read_accessor(doc, binary, anim["samplers"][0]["input"]), take.times, atol=1e-6)
    played = read_accessor(doc, binary, anim["samplers"][0]["output"]).reshape(F, 52)
    np.testing.assert_allclose(played, apple, atol=1e-6)
    quat = read_accessor(doc, binary, anim["samplers"][1]["output"])
    turned = Rotation.from_quat(quat[-1]) * Rotation.from_quat(quat[0]).inv()
    assert turned.magnitude() == pytest.approx(np.radians(40), abs=1e-4)
    v = np.load(out / "caricature_frames.npz")["vertices"]
    assert v.shape == (F, 42, 3)
    if validator_available():
        assert validate_gltf(out / "caricature.glb")["issues"]["numErrors"] == 0
    # another strength blends the rig with regular.glb: base x + s·(y − x)
    strong = tmp_path / "strong"
    assert main(["translate", "--avatar", str(avatar_dir), "--weights", str(wj), "--out", str(strong),
                 "--model-weights", str(weights), "--strength", "1.5"]) == 0
    base = [read_accessor(*parse_glb(p.read_bytes()), parse_glb(p.read_bytes())[0]["meshes"][0]["primitives"][0]
                          ["attributes"]["POSITION"])
            for p in (avatar_dir / "regular.glb", avatar_dir / "caricature.glb", strong / "caricature.glb")]
    np.testing.assert_allclose(base[2], base[0] + 1.5 * (base[1] - base[0]), atol=1e-5)
    assert main(["translate", "--avatar", str(avatar_dir), "--weights", str(wj), "--out", str(out),
                 "--strength", "3"]) == 2


def test_a_textured_caricature_gets_a_thumbnail_render(avatar_dir, tiny_model, tiny_trained):
    _, _, weights = tiny_trained
    rig_texture = SimpleNamespace(texture=np.full((16, 16, 3), (200, 120, 90), np.uint8),
                                  uv=tiny_model.uv, triangle_uv=tiny_model.triangle_uv)
    caricature_avatar(out_dir=avatar_dir, blendshapes=load_blendshapes(avatar_dir / "blendshapes.npz"),
                      texture=rig_texture, weights_dir=weights)
    image = cv2.imread(str(avatar_dir / "render_caricature.png"))
    assert image.shape == (256, 256, 3)
    background = np.all(image == image[0, 0], axis=2)
    assert 0.05 < 1 - background.mean() < 0.95, "the face covers part of the thumbnail, not none or all of it"
    assert not list(avatar_dir.glob("*.part*"))
