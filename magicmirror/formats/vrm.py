"""VRM 1.0 from an avatar's rig GLB: glTF 2.0 plus the VRMC_vrm extension (meta, humanoid bones,
expressions), what VTuber apps (VSeeFace, Warudo, VNyan, three-vrm) load.

vrm_from_glb takes a rig as formats.glb writes it (mesh nodes whose morph targets are Apple's 52
ARKit names in extras.targetNames; one or several meshes) and adds:
- a humanoid skeleton of translation-only nodes in VRM's rest pose (+Y up, facing +Z, metres, feet
  at 0): hips, spine, chest, neck, head, the eyes and the limbs VRM 1.0 requires; the face meshes
  hang under the head bone, so whatever turns the head turns them (no skinning needed);
- expressions: VRM's presets (aa ih ou ee oh, blink blinkLeft blinkRight, happy angry sad relaxed
  surprised, lookUp lookDown lookLeft lookRight) each as a combination of ARKit shapes (PRESETS),
  and a custom expression for each of the 52 names ("Perfect Sync"), binding that target on
  every mesh that has it;
- meta: name, version, authors, the VRM Public License 1.0 with conservative permissions (the
  avatar is a real person's likeness: only its author may use it, personal non-profit use, no
  redistribution or modification).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.gltf_builder import GltfBuilder, parse_glb, read_accessor

LICENSE_URL = "https://vrm.dev/licenses/1.0/"

# VRM preset -> ARKit shapes and weights (left/right as the subject's own).
PRESETS: dict[str, dict[str, float]] = {
    "aa": {"jawOpen": 0.9, "mouthLowerDownLeft": 0.3, "mouthLowerDownRight": 0.3},
    "ih": {"jawOpen": 0.25, "mouthStretchLeft": 0.5, "mouthStretchRight": 0.5},
    "ou": {"mouthPucker": 0.9, "mouthFunnel": 0.3, "jawOpen": 0.15},
    "ee": {"jawOpen": 0.15, "mouthStretchLeft": 0.7, "mouthStretchRight": 0.7, "mouthSmileLeft": 0.3,
           "mouthSmileRight": 0.3},
    "oh": {"mouthFunnel": 0.9, "jawOpen": 0.45},
    "blink": {"eyeBlinkLeft": 1.0, "eyeBlinkRight": 1.0},
    "blinkLeft": {"eyeBlinkLeft": 1.0},
    "blinkRight": {"eyeBlinkRight": 1.0},
    "happy": {"mouthSmileLeft": 1.0, "mouthSmileRight": 1.0, "cheekSquintLeft": 0.6, "cheekSquintRight": 0.6,
              "eyeSquintLeft": 0.4, "eyeSquintRight": 0.4},
    "angry": {"browDownLeft": 1.0, "browDownRight": 1.0, "noseSneerLeft": 0.5, "noseSneerRight": 0.5,
              "mouthFrownLeft": 0.5, "mouthFrownRight": 0.5, "eyeSquintLeft": 0.3, "eyeSquintRight": 0.3},
    "sad": {"browInnerUp": 1.0, "mouthFrownLeft": 0.8, "mouthFrownRight": 0.8, "mouthShrugLower": 0.3},
    "relaxed": {"mouthSmileLeft": 0.4, "mouthSmileRight": 0.4, "eyeBlinkLeft": 0.3, "eyeBlinkRight": 0.3},
    "surprised": {"browInnerUp": 1.0, "browOuterUpLeft": 1.0, "browOuterUpRight": 1.0, "eyeWideLeft": 1.0,
                  "eyeWideRight": 1.0, "jawOpen": 0.5},
    "lookUp": {"eyeLookUpLeft": 1.0, "eyeLookUpRight": 1.0},
    "lookDown": {"eyeLookDownLeft": 1.0, "eyeLookDownRight": 1.0},
    "lookLeft": {"eyeLookOutLeft": 1.0, "eyeLookInRight": 1.0},
    "lookRight": {"eyeLookInLeft": 1.0, "eyeLookOutRight": 1.0},
}
BLINKS, LOOKS, MOUTHS = ("blink", "blinkLeft", "blinkRight"), ("lookUp", "lookDown", "lookLeft", "lookRight"), \
    ("aa", "ih", "ou", "ee", "oh")

# Humanoid bones: (name, parent, offset from the parent in m); +X is the avatar's own left.
SKELETON: tuple[tuple[str, str | None, tuple[float, float, float]], ...] = (
    ("hips", None, (0.0, 0.95, 0.0)), ("spine", "hips", (0.0, 0.1, 0.0)), ("chest", "spine", (0.0, 0.15, 0.0)),
    ("neck", "chest", (0.0, 0.17, 0.0)), ("head", "neck", (0.0, 0.08, 0.0)),
    ("leftUpperLeg", "hips", (0.09, -0.05, 0.0)), ("leftLowerLeg", "leftUpperLeg", (0.0, -0.42, 0.0)),
    ("leftFoot", "leftLowerLeg", (0.0, -0.42, 0.0)),
    ("rightUpperLeg", "hips", (-0.09, -0.05, 0.0)), ("rightLowerLeg", "rightUpperLeg", (0.0, -0.42, 0.0)),
    ("rightFoot", "rightLowerLeg", (0.0, -0.42, 0.0)),
    ("leftUpperArm", "chest", (0.18, 0.12, 0.0)), ("leftLowerArm", "leftUpperArm", (0.27, 0.0, 0.0)),
    ("leftHand", "leftLowerArm", (0.25, 0.0, 0.0)),
    ("rightUpperArm", "chest", (-0.18, 0.12, 0.0)), ("rightLowerArm", "rightUpperArm", (-0.27, 0.0, 0.0)),
    ("rightHand", "rightLowerArm", (-0.25, 0.0, 0.0)),
)


@dataclass(frozen=True)
class VrmMeta:
    """VRMC_vrm.meta: the avatar's name and authors; the licence fields are fixed (module docstring)."""

    name: str
    authors: tuple[str, ...] = ("Magic Mirror",)
    version: str = "1"
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"name": self.name, "version": self.version, "authors": list(self.authors),
                "licenseUrl": LICENSE_URL, "avatarPermission": "onlyAuthor",
                "allowExcessivelyViolentUsage": False, "allowExcessivelySexualUsage": False,
                "commercialUsage": "personalNonProfit", "allowPoliticalOrReligiousUsage": False,
                "allowAntisocialOrHateUsage": False, "creditNotation": "required",
                "allowRedistribution": False, "modification": "prohibited", **self.extra}


def _face_meshes(doc: dict) -> list[tuple[int, list[str]]]:
    """(node index, target names) of every scene node with a mesh whose targets are named."""
    out = []
    for i, node in enumerate(doc.get("nodes", [])):
        if "mesh" in node:
            names = doc["meshes"][node["mesh"]].get("extras", {}).get("targetNames") or []
            out.append((i, list(names)))
    return out


def _bounds(doc: dict, binary: bytes, nodes: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) in m of the POSITION accessors of the nodes' meshes."""
    points = []
    for i in nodes:
        for prim in doc["meshes"][doc["nodes"][i]["mesh"]]["primitives"]:
            points.append(read_accessor(doc, binary, prim["attributes"]["POSITION"]))
    stacked = np.concatenate(points)
    return stacked.min(0), stacked.max(0)


def _skeleton(builder: GltfBuilder, lo: np.ndarray, hi: np.ndarray) -> tuple[dict[str, int], list[float]]:
    """Add the humanoid bones (and the eyes, placed on the face's bounding box): (bone -> node,
    the face's translation under the head bone in m)."""
    nodes: dict[str, int] = {}
    for name, parent, offset in SKELETON:
        nodes[name] = builder.add("nodes", {"name": name, "translation": list(offset)})
        if parent is not None:
            builder.doc["nodes"][nodes[parent]].setdefault("children", []).append(nodes[name])
    centre, size = 0.5 * (lo + hi), hi - lo
    # the face's bounding-box centre sits 8 cm above the head bone; the eyes a fifth of the width out
    face_offset = np.array([0.0, 0.08, 0.0]) - centre * np.array([1, 1, 0])
    for side, sign in (("leftEye", 1.0), ("rightEye", -1.0)):
        eye = centre + np.array([sign * 0.2 * size[0], 0.12 * size[1], 0.3 * size[2]]) + face_offset
        nodes[side] = builder.add("nodes", {"name": side, "translation": [float(x) for x in eye]})
        builder.doc["nodes"][nodes["head"]].setdefault("children", []).append(nodes[side])
    return nodes, [float(x) for x in face_offset]


def _binds(meshes: list[tuple[int, list[str]]], weights: dict[str, float]) -> list[dict]:
    return [{"node": node, "index": names.index(name), "weight": float(w)}
            for name, w in weights.items() for node, names in meshes if name in names]


def _expressions(meshes: list[tuple[int, list[str]]]) -> dict:
    """VRMC_vrm.expressions: the presets (ARKit combinations) and the 52 as custom expressions."""
    def expression(weights: dict[str, float], name: str) -> dict:
        e = {"morphTargetBinds": _binds(meshes, weights), "isBinary": False}
        if name in MOUTHS:
            e["overrideMouth"] = "none"
        if name in BLINKS:
            e["overrideBlink"] = "none"
        if name in ("happy", "angry", "sad", "relaxed", "surprised"):
            e.update(overrideBlink="blend", overrideLookAt="none", overrideMouth="blend")
        return e

    preset = {name: expression(weights, name) for name, weights in PRESETS.items()}
    custom = {name: expression({name: 1.0}, name) for name in APPLE_NAMES}
    return {"preset": preset, "custom": custom}


def vrm_from_glb(glb: bytes, meta: VrmMeta) -> bytes:
    """A rig .glb (Apple-named morph targets, formats.glb) -> .vrm bytes (VRM 1.0); ValueError when
    the GLB has no mesh with named morph targets."""
    doc, binary = parse_glb(glb)
    meshes = [(i, names) for i, names in _face_meshes(doc) if names]
    if not meshes:
        raise ValueError("the GLB has no mesh with named morph targets to make VRM expressions from")
    builder = GltfBuilder.from_glb(glb)
    lo, hi = _bounds(doc, binary, [i for i, _ in _face_meshes(doc)])
    bones, offset = _skeleton(builder, lo, hi)
    scene = builder.doc["scenes"][builder.doc.get("scene", 0)]
    face = builder.add("nodes", {"name": "face", "translation": offset, "children": list(scene["nodes"])})
    builder.doc["nodes"][bones["head"]].setdefault("children", []).append(face)
    scene["nodes"] = [bones["hips"]]
    human = {name: {"node": index} for name, index in bones.items()}
    look_range = {"inputMaxValue": 20.0, "outputScale": 1.0}
    builder.doc.setdefault("extensionsUsed", []).append("VRMC_vrm")
    builder.doc.setdefault("extensions", {})["VRMC_vrm"] = {
        "specVersion": "1.0", "meta": meta.to_json(), "humanoid": {"humanBones": human},
        "expressions": _expressions(meshes),
        "lookAt": {"type": "expression", "offsetFromHeadBone": [0.0, 0.06, 0.0],
                   "rangeMapHorizontalInner": look_range, "rangeMapHorizontalOuter": look_range,
                   "rangeMapVerticalDown": look_range, "rangeMapVerticalUp": look_range},
    }
    return builder.to_glb()
