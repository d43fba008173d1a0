"""VRM 1.0 from a rig GLB: VRMC_vrm meta, humanoid bones (head, neck, eyes and VRM's required
ones), the 17 presets from ARKit combinations and the 52 as custom expressions, on every mesh
that has the shape; the glTF validator reports no error."""

import json

import numpy as np
import pytest

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.library import builtin_blendshapes
from magicmirror.formats.glb import FaceMesh, add_face_mesh, face_mesh_glb
from magicmirror.formats.gltf_builder import GltfBuilder, parse_glb
from magicmirror.formats.gltf_validation import validate_gltf, validator_available
from magicmirror.formats.vrm import PRESETS, VrmMeta, vrm_from_glb

REQUIRED_BONES = {"hips", "spine", "head", "leftUpperLeg", "leftLowerLeg", "leftFoot", "rightUpperLeg",
                  "rightLowerLeg", "rightFoot", "leftUpperArm", "leftLowerArm", "leftHand", "rightUpperArm",
                  "rightLowerArm", "rightHand"}
VRM_PRESETS = {"aa", "ih", "ou", "ee", "oh", "blink", "blinkLeft", "blinkRight", "happy", "angry", "sad",
               "relaxed", "surprised", "lookUp", "lookDown", "lookLeft", "lookRight"}


@pytest.fixture(scope="module")
def rig_glb() -> bytes:
    rig = builtin_blendshapes()
    return face_mesh_glb(FaceMesh(rig.b0, rig.triangles, rig.deltas, rig.names), "caricature")


def test_vrm_has_meta_bones_presets_and_perfect_sync(rig_glb, tmp_path):
    doc, _ = parse_glb(vrm_from_glb(rig_glb, VrmMeta("Ada (caricature)", ("Ada",))))
    vrm = doc["extensions"]["VRMC_vrm"]
    assert doc["extensionsUsed"] == ["VRMC_vrm"] and vrm["specVersion"] == "1.0"
    meta = vrm["meta"]
    assert meta["name"] == "Ada (caricature)" and meta["authors"] == ["Ada"]
    assert meta["licenseUrl"].startswith("https://vrm.dev/licenses/1.0") and meta["allowRedistribution"] is False
    bones = vrm["humanoid"]["humanBones"]
    assert REQUIRED_BONES | {"neck", "leftEye", "rightEye"} <= set(bones)
    nodes = doc["nodes"]
    for bone in bones.values():  # VRM 1.0's rest pose: translation only
        assert not {"rotation", "scale", "matrix"} & set(nodes[bone["node"]])
    assert set(vrm["expressions"]["preset"]) == VRM_PRESETS == set(PRESETS)
    assert set(vrm["expressions"]["custom"]) == set(APPLE_NAMES)
    face = next(i for i, n in enumerate(nodes) if "mesh" in n)
    targets = doc["meshes"][nodes[face]["mesh"]]["extras"]["targetNames"]
    jaw = vrm["expressions"]["custom"]["jawOpen"]["morphTargetBinds"]
    assert jaw == [{"node": face, "index": targets.index("jawOpen"), "weight": 1.0}]
    blink = vrm["expressions"]["preset"]["blink"]["morphTargetBinds"]
    assert {targets[b["index"]] for b in blink} == {"eyeBlinkLeft", "eyeBlinkRight"}
    # the face hangs under the head bone, so turning the head turns it
    head = nodes[bones["head"]["node"]]
    assert any("mesh" in nodes[c] or any("mesh" in nodes[g] for g in nodes[c].get("children", []))
               for c in head["children"])
    # the rest pose stands on the ground: hips high above 0, the face near 1.5 m
    assert nodes[bones["hips"]["node"]]["translation"][1] > 0.8
    if validator_available():
        path = tmp_path / "c.vrm"
        path.write_bytes(vrm_from_glb(rig_glb, VrmMeta("x")))
        report = validate_gltf(path)
        assert report["issues"]["numErrors"] == 0, json.dumps(report["issues"]["messages"][:5])


def test_expressions_bind_every_mesh_that_has_the_shape():
    # a whole head as several named meshes (head, eyes ...): a blink binds on each that has it
    rng = np.random.default_rng(0)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    builder = GltfBuilder()
    nodes = [
        add_face_mesh(
            builder, FaceMesh(v + i, np.array([[0, 1, 2]]), rng.normal(size=(2, 3, 3)), ("eyeBlink_L", "jawOpen")), name
        )
        for i, name in enumerate(("head", "eye_L"))
    ]
    builder.doc["scenes"], builder.doc["scene"] = [{"nodes": nodes}], 0
    doc, _ = parse_glb(vrm_from_glb(builder.to_glb(), VrmMeta("two meshes")))
    binds = doc["extensions"]["VRMC_vrm"]["expressions"]["custom"]["eyeBlinkLeft"]["morphTargetBinds"]
    assert sorted(b["node"] for b in binds) == sorted(nodes)


def test_a_glb_without_named_targets_is_refused():
    builder = GltfBuilder()
    node = add_face_mesh(builder, FaceMesh(np.eye(3), np.array([[0, 1, 2]]), np.zeros((0, 3, 3)), ()))
    builder.doc["scenes"], builder.doc["scene"] = [{"nodes": [node]}], 0
    with pytest.raises(ValueError, match="named morph targets"):
        vrm_from_glb(builder.to_glb(), VrmMeta("none"))
