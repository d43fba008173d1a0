"""write_texture_assets: files, renders that show a textured face, a loadable GLB."""

import cv2
import numpy as np
import trimesh

from magicmirror.texture import build_texture, write_texture_assets
from magicmirror.texture.assets import labels_image, renders, seam_mask
from magicmirror.texture.render import BACKGROUND, orbit_camera, render


def test_assets_are_written_and_renders_show_a_textured_face(tmp_path, face_mesh, synthetic_views):
    v, t, uv, tuv = face_mesh
    images, cameras = synthetic_views
    results = {s: build_texture(images, cameras, v, t, uv, tuv, style=s, size=256) for s in ("comic", "ink")}
    names = write_texture_assets(tmp_path, results["comic"], v, t, np.zeros((1,) + v.shape), ["jawOpen"])
    assert set(names) == {"texture.png", "labels.png", "labels.npy", "render_front.png", "render_left.png",
                          "render_right.png", "regular.glb"}
    for n in names:
        assert (tmp_path / n).stat().st_size > 0
    labels = np.load(tmp_path / "labels.npy")
    r = results["comic"]
    assert labels.dtype == np.uint8 and labels.shape == r.labels.shape
    np.testing.assert_array_equal(labels[r.labels >= 0], r.labels[r.labels >= 0])
    assert set(np.unique(labels[(r.labels < 0) & r.covered])) <= {254}
    assert set(np.unique(labels[~r.covered])) == {255}
    assert set(np.unique(labels)) <= {0, 1, 2, 254, 255}
    front = cv2.cvtColor(cv2.imread(str(tmp_path / "render_front.png")), cv2.COLOR_BGR2RGB)
    mask = render(v, t, uv, tuv, results["comic"].texture, orbit_camera(v, 0.0, 512))[1]
    face = front[mask].astype(int)
    assert mask.mean() > 0.1
    assert (np.abs(face - np.array(BACKGROUND)).sum(axis=1) > 30).mean() > 0.9
    assert face.std(axis=0).mean() > 10     # textured, not flat
    other = renders(results["ink"], v, t)["front"]
    assert np.abs(other[mask].astype(int) - face).mean() > 5
    scene = trimesh.load(tmp_path / "regular.glb")
    geom = next(iter(scene.geometry.values()))
    assert geom.visual.uv is not None and len(geom.faces) == len(t)


def test_labels_image_marks_seams_in_cyan():
    labels = np.zeros((8, 8), np.int16)
    labels[:, 4:] = 1
    labels[0, 0] = -1
    assert seam_mask(labels)[:, 3:5].all() and seam_mask(labels)[:, :3].sum() == 0
    img = labels_image(labels)
    assert (img[:, 3] == (0, 255, 255)).all()
    assert (img[0, 0] == 0).all()
