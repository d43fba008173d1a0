"""The whole-head GLB: named meshes, morph targets on the moving parts, follow maps that rebuild
every part from the face alone (what the browser's live view does)."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.avatar.head_assets import build_head_assets, glb_parts, posed_parts
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.library import load_builtin
from magicmirror.formats.glb import parts_glb
from magicmirror.formats.gltf_builder import parse_glb, read_accessor
from magicmirror.formats.gltf_validation import validate_gltf, validator_available


@pytest.fixture(scope="module")
def rig():
    model = load_builtin()
    assets = build_head_assets([], [], model.neutral, model.triangles, None)
    return model, assets


def test_glb_has_named_parts_with_their_targets(rig, tmp_path):
    model, assets = rig
    names = model.expression_names
    data = parts_glb(glb_parts(assets, model.neutral, model.expression_modes, names))
    doc, _ = parse_glb(data)
    assert [m["name"] for m in doc["meshes"]] == ["head", "eye_L", "eye_R", "teeth", "tongue"]
    root = doc["scenes"][0]["nodes"]
    assert len(root) == 1 and len(doc["nodes"][root[0]]["children"]) == 4
    targets = {m["name"]: m["extras"]["targetNames"] for m in doc["meshes"]}
    assert targets["head"] == list(APPLE_NAMES)  # the file speaks Apple's 52 (formats.glb.exported_targets)
    assert "eyeLookOutLeft" in targets["eye_L"] and "jawOpen" in targets["teeth"] and "tongueOut" in targets["tongue"]
    if validator_available():
        path = tmp_path / "head.glb"
        path.write_bytes(data)
        assert validate_gltf(path)["issues"]["numErrors"] == 0


def test_follow_maps_rebuild_the_parts_from_the_face(rig):
    model, assets = rig
    face = model.neutral + model.expression_modes[list(model.expression_names).index("jawOpen")]
    data = parts_glb(glb_parts(assets, model.neutral, model.expression_modes, model.expression_names))
    doc, binary = parse_glb(data)
    expected = posed_parts(assets, face)
    for mesh, want in zip(doc["meshes"], expected, strict=True):
        extras = mesh["extras"]
        k = extras["followK"]
        rest = read_accessor(doc, binary, mesh["primitives"][0]["attributes"]["POSITION"]) * 100.0  # m -> cm
        index = np.asarray(extras["followIndex"]).reshape(-1, k)
        weight = np.asarray(extras["followWeight"]).reshape(-1, k)
        moved = rest + np.einsum("nkd,nk->nd", (face - model.neutral)[index], weight)
        np.testing.assert_allclose(moved, want[extras["sourceVertex"]], atol=2e-3)


def test_takes_animate_every_part_and_blending_covers_every_part(rig):
    from magicmirror.formats.glb_animation import animate_rig_glb, blend_rig_glbs

    model, assets = rig
    regular = parts_glb(glb_parts(assets, model.neutral, model.expression_modes, model.expression_names))
    shifted = model.neutral + np.array([0.0, 0.5, 0.0], np.float32)
    caricature = parts_glb(glb_parts(assets, shifted, model.expression_modes, model.expression_names))
    take = animate_rig_glb(regular, np.array([0.0, 0.1]), np.array([[0.0], [1.0]]), ["jawOpen"])
    doc, binary = parse_glb(take)
    animated = {doc["nodes"][c["target"]["node"]]["name"] for c in doc["animations"][0]["channels"]}
    assert animated == {"head", "eye_L", "eye_R", "teeth", "tongue"}
    teeth = next(c for c in doc["animations"][0]["channels"] if doc["nodes"][c["target"]["node"]]["name"] == "teeth")
    names = doc["meshes"][doc["nodes"][teeth["target"]["node"]]["mesh"]]["extras"]["targetNames"]
    out = read_accessor(doc, binary, doc["animations"][0]["samplers"][teeth["sampler"]]["output"])
    assert out.reshape(2, len(names))[1, names.index("jawOpen")] == 1.0
    doc_half, bin_half = parse_glb(blend_rig_glbs(regular, caricature, 0.5))
    for mesh in doc_half["meshes"]:  # every part half way between the two rigs
        index = mesh["primitives"][0]["attributes"]["POSITION"]
        pos = read_accessor(doc_half, bin_half, index)
        base, far = read_accessor(*parse_glb(regular), index), read_accessor(*parse_glb(caricature), index)
        assert np.abs(far - base).max() > 1e-3
        np.testing.assert_allclose(pos, 0.5 * (base + far), atol=1e-6)


def test_part_targets_are_each_face_delta_followed_plus_the_parts_own(rig):
    from magicmirror.avatar.head_assets import _part_deltas

    model, assets = rig
    names, deltas = tuple(model.expression_names), model.expression_modes
    for part in assets.head.parts:
        got_names, got = _part_deltas(part, deltas, names, keep_all=True)
        for i, name in enumerate(names):
            want = part.follow(deltas[i]) + part.targets.get(name, 0.0)
            np.testing.assert_array_equal(got[got_names.index(name)], want)  # bit-exact: the same sums
