import json
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from magicmirror.cli.main import main
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.blendshapes import BlendshapeModel, load_blendshapes, save_blendshapes
from magicmirror.translation.avatar import (
    caricature_avatar,
    read_weights_json,
    translate_avatar_sequence,
)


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


def test_translate_sequence_and_cli(avatar_dir, tiny_trained, tmp_path):
    _, _, weights = tiny_trained
    frames = [{"weights": [float(t), 0.5]} for t in np.linspace(0, 1, 7)]
    wj = tmp_path / "weights.json"
    wj.write_text(json.dumps({"fps": 25, "names": ["browDownLeft", "cheekPuff"], "frames": frames}))
    w, fps = read_weights_json(wj, ("browDown_L", "cheekPuff_L", "other"))
    assert fps == 25 and w.shape == (7, 3) and w[-1, 0] == 1.0 and np.all(w[:, 1] == 0.5) and np.all(w[:, 2] == 0)
    out = tmp_path / "out"
    summary = translate_avatar_sequence(avatar_dir, wj, out, 1.0, weights)
    v = np.load(out / "caricature_frames.npz")["vertices"]
    assert summary["frames"] == 7 and v.shape == (7, 42, 3) and (out / "caricature.glb").stat().st_size > 0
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
