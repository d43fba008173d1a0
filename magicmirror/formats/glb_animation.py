"""A take played on an avatar's rig GLB (the video job, POST /v1/avatars/{id}/animation,
`magicmirror translate`): animate_rig_glb adds one animation of the rig's own ARKit-named morph
weights and the head's rotation and translation; blend_rig_glbs makes the rig at another
caricature strength from the regular and caricature GLBs. three.js and Blender play both.

Rig vertices are centimetres in the model frame (docs/conventions.md); formats.glb writes metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from magicmirror.facemodel.arkit import ArkitMap
from magicmirror.formats.glb import CM_TO_M
from magicmirror.formats.gltf_builder import GltfBuilder, parse_glb, read_accessor

# OpenCV camera (y down, z forward) -> glTF view (y up, z towards the viewer).
CV_TO_GLTF = np.diag([1.0, -1.0, -1.0])


def _rig_accessors(doc: dict) -> list[tuple[dict, list[int]]]:
    """Per mesh (the rig's first; a whole head's parts after it): (its extras, [POSITION, NORMAL,
    each target's POSITION] accessor indices)."""
    out = []
    for mesh in doc["meshes"]:
        prim = mesh["primitives"][0]
        out.append((mesh.get("extras", {}),
                    [prim["attributes"]["POSITION"], prim["attributes"]["NORMAL"]]
                    + [t["POSITION"] for t in prim.get("targets", [])]))
    return out


def blend_rig_glbs(regular: bytes, caricature: bytes, strength: float) -> bytes:
    """The caricature rig at another exaggeration strength: x + s·(y − x) for the base shape and each
    morph target, x from the regular rig and y from the caricature rig (both formats.glb, the same
    vertices and target names, as an avatar build writes them), like the live translation's
    strength (translation.smoothing.apply_strength); normals blend and renormalize. ValueError when
    the two rigs do not match vertex for vertex."""
    doc_r, bin_r = parse_glb(regular)
    doc_c, bin_c = parse_glb(caricature)
    meshes_r, meshes_c = _rig_accessors(doc_r), _rig_accessors(doc_c)
    if len(meshes_r) != len(meshes_c):
        raise ValueError("the regular and caricature rigs differ in meshes")
    builder = GltfBuilder.from_glb(caricature)
    for (extras_r, acc_r), (extras_c, acc_c) in zip(meshes_r, meshes_c, strict=True):
        if extras_r.get("targetNames") != extras_c.get("targetNames") or \
                extras_r.get("sourceVertex") != extras_c.get("sourceVertex") or len(acc_r) != len(acc_c):
            raise ValueError("the regular and caricature rigs differ in targets or vertices")
        for k, (i, j) in enumerate(zip(acc_r, acc_c, strict=True)):
            x, y = read_accessor(doc_r, bin_r, i), read_accessor(doc_c, bin_c, j)
            if x.shape != y.shape:
                raise ValueError("the regular and caricature rigs differ in vertices")
            blended = x + strength * (y - x)
            if k == 1:  # normals
                length = np.linalg.norm(blended, axis=1, keepdims=True)
                blended = np.where(length > 0, blended / np.maximum(length, 1e-20), y)
            builder.overwrite_accessor(j, blended)
    return builder.to_glb()


def animate_rig_glb(glb: bytes, times: np.ndarray, weights: np.ndarray, names: Sequence[str],
                    rotations: np.ndarray | None = None, name: str = "take",
                    translations: np.ndarray | None = None) -> bytes:
    """A rig .glb (formats.glb: a mesh node with morph targets named in extras.targetNames, and
    for a whole head its parts as child nodes) plus one LINEAR animation of the morph weights (each
    part's by target name) and, given rotations and translations, of the root node's.

    times (F,) s strictly increasing; weights (F, len(names)) for `names` (targets left out stay 0;
    a name the rig lacks is a ValueError; Apple names play on a rig with the older _L/_R targets);
    rotations (F, 3, 3) head rotations model -> OpenCV camera (tracking's R; a frontal face is
    diag(1, -1, -1)), played as the node's rotation in glTF's frame; translations (F, 3) cm camera
    frame, played as the node's translation relative to their median (m, glTF's frame)."""
    times = np.asarray(times, np.float32)
    weights = np.asarray(weights, np.float32)
    if times.ndim != 1 or len(times) < 1 or weights.shape != (len(times), len(names)):
        raise ValueError(f"times {times.shape} and weights {weights.shape}: expected (F,) and (F, {len(names)})")
    if np.any(np.diff(times) <= 0) or times[0] < 0:
        raise ValueError("times must start at ≥ 0 s and increase strictly")
    builder = GltfBuilder.from_glb(glb)
    doc = builder.doc
    scene = doc.get("scenes", [{}])[doc.get("scene", 0)]
    node = next((i for i in scene.get("nodes", []) if "mesh" in doc["nodes"][i]), None)
    if node is None:
        raise ValueError("the GLB's scene has no mesh node")
    targets = doc["meshes"][doc["nodes"][node]["mesh"]].get("extras", {}).get("targetNames")
    if not targets:
        raise ValueError("the GLB's mesh has no named morph targets")
    column = {n: i for i, n in enumerate(targets)}
    if any(n not in column for n in names):  # ARKit in one spelling, the rig in the other
        try:
            apple = ArkitMap.of(tuple(names)).weights_to_apple(weights)
            weights, names = ArkitMap.of(tuple(targets)).weights_from_apple(apple).astype(np.float32), targets
        except ValueError:
            pass  # not ARKit names: reported below
    unknown = [n for n in names if n not in column]
    if unknown:
        raise ValueError(f"not morph targets of this rig: {', '.join(unknown[:5])}")
    full = np.zeros((len(times), len(targets)), np.float32)
    full[:, [column[n] for n in names]] = weights
    keys = builder.add_accessor(times, min_max=True)
    samplers = [{"input": keys, "output": builder.add_accessor(full.reshape(-1)), "interpolation": "LINEAR"}]
    channels = [{"sampler": 0, "target": {"node": node, "path": "weights"}}]
    for part in doc["nodes"][node].get("children", []):  # a whole head's parts: their own targets
        part_targets = doc["meshes"][doc["nodes"][part]["mesh"]].get("extras", {}).get("targetNames") \
            if "mesh" in doc["nodes"][part] else None
        if part_targets:
            cols = np.zeros((len(times), len(part_targets)), np.float32)
            for c, target in enumerate(part_targets):
                if target in column:
                    cols[:, c] = full[:, column[target]]
            samplers.append({"input": keys, "output": builder.add_accessor(cols.reshape(-1)),
                             "interpolation": "LINEAR"})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": part, "path": "weights"}})
    if rotations is not None:
        rotations = np.asarray(rotations, np.float64)
        if rotations.shape != (len(times), 3, 3):
            raise ValueError(f"rotations {rotations.shape}: expected ({len(times)}, 3, 3)")
        quat = Rotation.from_matrix(CV_TO_GLTF @ rotations).as_quat()  # (F, 4) x, y, z, w
        # Consecutive keys on the same side of the quaternion sphere: players slerp the short way.
        flips = np.cumprod(np.where(np.sum(quat[1:] * quat[:-1], axis=1) < 0, -1.0, 1.0))
        quat[1:] *= flips[:, None]
        samplers.append({"input": keys, "output": builder.add_accessor(quat), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": "rotation"}})
    if translations is not None:
        translations = np.asarray(translations, np.float64)
        if translations.shape != (len(times), 3):
            raise ValueError(f"translations {translations.shape}: expected ({len(times)}, 3)")
        moved = (translations - np.median(translations, axis=0)) @ CV_TO_GLTF.T * CM_TO_M
        samplers.append({"input": keys, "output": builder.add_accessor(moved), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": "translation"}})
    builder.add("animations", {"name": name, "samplers": samplers, "channels": channels})
    return builder.to_glb()
