"""build_texture on synthetic views of a known textured face (the builtin pack's mesh)."""

import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.texture import build_texture
from magicmirror.texture.render import orbit_camera
from magicmirror.texture.uv_layout import choose_layout, uv_quality


def test_rebuilds_the_known_texture_from_three_views(face_mesh, known_texture, synthetic_views):
    v, t, uv, tuv = face_mesh
    images, cameras = synthetic_views
    calls = []
    r = build_texture(images, cameras, v, t, uv, tuv, style="none", size=256, progress=calls.append)
    assert r.uv_source == "pack"
    assert r.texture.shape == (256, 256, 3) and r.labels.shape == (256, 256)
    assert r.fill_fraction > 0.9
    assert len(r.views_used) == 3
    seen = r.face_mask & (r.labels >= 0)
    err = np.abs(r.texture.astype(float) - known_texture.astype(float))[seen]
    assert err.mean() < 8.0
    assert r.seam_energy <= r.seam_energy_best_view
    assert calls[-1] == 1.0 and all(0 <= c <= 1 for c in calls) and calls == sorted(calls)
    assert r.summary()["uv_source"] == "pack"


def test_unseen_texels_are_filled_and_single_view_gives_one_label(face_mesh, synthetic_views):
    v, t, uv, tuv = face_mesh
    images, cameras = synthetic_views
    r = build_texture(images[:1], cameras[:1], v, t, uv, tuv, style="comic", size=128)
    assert r.views_used == [0]
    assert set(np.unique(r.labels)) <= {-1, 0}
    assert (r.labels == -1).any()
    assert r.texture[r.face_mask].std() > 1    # filled, not a constant


def test_xatlas_replaces_overlapping_uvs_and_keeps_the_vertex_mapping(face_mesh):
    v, t, uv, tuv = face_mesh
    bad_uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.5, 0.9]], np.float32)
    bad_tuv = np.tile(np.arange(3), (len(t), 1))
    layout = choose_layout(v, t, bad_uv, bad_tuv)
    assert layout.source == "xatlas"
    assert layout.triangle_uv.shape == t.shape
    overlap, stretch, inside = uv_quality(v, t, layout.uv, layout.triangle_uv)
    assert overlap < 0.005 and inside
    assert choose_layout(v, t, None, None).source == "xatlas"


def test_bad_inputs_raise_input_errors(face_mesh, synthetic_views):
    v, t, uv, tuv = face_mesh
    images, cameras = synthetic_views
    with pytest.raises(InputError, match="images for"):
        build_texture(images[:2], cameras, v, t, uv, tuv, size=128)
    with pytest.raises(InputError, match="camera"):
        build_texture([images[0][:100]], cameras[:1], v, t, uv, tuv, size=128)
    with pytest.raises(InputError, match="style"):
        build_texture(images, cameras, v, t, uv, tuv, style="nope", size=128)


def test_camera_looking_away_sees_nothing(face_mesh, synthetic_views):
    v, t, uv, tuv = face_mesh
    images, _ = synthetic_views
    behind = orbit_camera(v, 180.0, size=384)
    r = build_texture(images[:1], [behind], v, t, uv, tuv, style="none", size=128)
    assert r.fill_fraction < 0.05 and r.views_used == []
