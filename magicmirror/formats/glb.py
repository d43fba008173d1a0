"""A face mesh with ARKit-named morph targets (and optionally a texture) as binary glTF.

Input in the model frame, centimetres (docs/conventions.md); the file is in metres (glTF's unit),
+Y up like glTF. Morph target names go in mesh.extras.targetNames, which three.js and Blender read. A rig whose
targets are ARKit blendshapes is written with Apple's exact 52 (facemodel.arkit.ArkitMap).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from magicmirror.facemodel.arkit import APPLE_NAMES, ArkitMap, to_apple
from magicmirror.formats.gltf_builder import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, UINT32, GltfBuilder

CM_TO_M = 0.01
# a sparse morph target leaves out the vertices it moves under 0.1 mm (a 1024-px render's pixel is 0.3 mm on a head)
SPARSE_ZERO_CM = 0.01


@dataclass(frozen=True)
class FaceMesh:
    """vertices (n, 3) cm; triangles (f, 3) int, counter-clockwise from outside; deltas (k, n, 3) cm
    morph targets; names k target names; uv (n, 2) per-vertex texture coordinates in [0, 1], v up,
    or None; texture (h, w, 3) uint8 RGB (row 0 at v = 1) or None; source_vertex (n,) int, the
    model vertex each mesh vertex copies where uv seams split vertices, or None (same order): stored
    in mesh.extras.sourceVertex so a client can drive the mesh with model-topology vertices;
    extras: more JSON-ready entries for mesh.extras (e.g. a head part's follow map);
    sparse_targets: morph targets as sparse accessors (the vertices they move by more than
    SPARSE_ZERO_CM; none for a target that moves nothing), for rigs whose targets are local (the
    ICT head's)."""

    vertices: np.ndarray
    triangles: np.ndarray
    deltas: np.ndarray
    names: tuple[str, ...]
    uv: np.ndarray | None = None
    texture: np.ndarray | None = None
    source_vertex: np.ndarray | None = None
    extras: dict | None = None
    sparse_targets: bool = False


def split_uv_seams(triangles: np.ndarray, uv: np.ndarray, triangle_uv: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """glTF wants one uv per vertex: split vertices on uv seams.

    (f, 3) vertex triangles, (n_uv, 2) uv, (f, 3) uv triangles -> (vertex_of (n',) original vertex of
    each output vertex, uv (n', 2), triangles (f, 3) over the output vertices). Index any per-vertex
    array (positions, deltas) with vertex_of."""
    pairs = np.stack([triangles.ravel(), triangle_uv.ravel()], axis=1)
    unique, inverse = np.unique(pairs, axis=0, return_inverse=True)
    return unique[:, 0], uv[unique[:, 1]], inverse.reshape(triangles.shape).astype(np.int64)


def _normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    v = vertices[triangles]
    fn = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    vn = np.zeros_like(vertices)
    for c in range(3):
        np.add.at(vn, triangles[:, c], fn)
    norm = np.linalg.norm(vn, axis=1, keepdims=True)
    return np.where(norm > 0, vn / np.maximum(norm, 1e-20), np.array([0.0, 0.0, 1.0]))


def exported_targets(names: tuple[str, ...], deltas: np.ndarray) -> tuple[tuple[str, ...], np.ndarray]:
    """The morph targets as the file names them: ARKit blendshapes as Apple's 52 ((52, n, 3) deltas),
    any other targets (a sequence's components) as they are."""
    if not names or any(to_apple(n) not in APPLE_NAMES for n in names):
        return names, deltas
    return APPLE_NAMES, ArkitMap.of(names).deltas_to_apple(deltas)


def add_face_mesh(builder: GltfBuilder, mesh: FaceMesh, name: str = "face") -> int:
    """Add the mesh (with its morph targets, material and texture) and a node; returns the node index."""
    names, deltas = exported_targets(tuple(mesh.names), np.asarray(mesh.deltas))
    v = np.asarray(mesh.vertices, np.float64) * CM_TO_M
    attributes = {"POSITION": builder.add_accessor(v, target=ARRAY_BUFFER, min_max=True),
                  "NORMAL": builder.add_accessor(_normals(v, np.asarray(mesh.triangles)), target=ARRAY_BUFFER)}
    material = {"name": f"{name}_material", "doubleSided": False,
                "pbrMetallicRoughness": {"baseColorFactor": [0.85, 0.72, 0.64, 1.0], "metallicFactor": 0.0,
                                         "roughnessFactor": 0.8}}
    if mesh.uv is not None:
        uv = np.asarray(mesh.uv, np.float64).copy()
        uv[:, 1] = 1.0 - uv[:, 1]  # glTF's uv origin is the image's top-left
        attributes["TEXCOORD_0"] = builder.add_accessor(uv, target=ARRAY_BUFFER)
        if mesh.texture is not None:
            ok, png = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(mesh.texture), cv2.COLOR_RGB2BGR))
            if not ok:
                raise ValueError("texture could not be encoded as PNG")
            material["pbrMetallicRoughness"]["baseColorTexture"] = {"index": builder.add_png_texture(png.tobytes())}
            material["pbrMetallicRoughness"]["baseColorFactor"] = [1.0, 1.0, 1.0, 1.0]
    indices = builder.add_accessor(np.asarray(mesh.triangles).ravel(), UINT32, ELEMENT_ARRAY_BUFFER)
    if mesh.sparse_targets:
        targets = [{"POSITION": builder.add_sparse_accessor(np.asarray(d, np.float64) * CM_TO_M,
                                                                  SPARSE_ZERO_CM * CM_TO_M)} for d in deltas]
    else:
        targets = [{"POSITION": builder.add_accessor(np.asarray(d, np.float64) * CM_TO_M, target=ARRAY_BUFFER,
                                                     min_max=True)} for d in deltas]
    primitive = {"attributes": attributes, "indices": indices, "mode": 4,
                 "material": builder.add("materials", material)}
    gltf_mesh = {"name": name, "primitives": [primitive]}
    extras: dict = {}
    if targets:
        primitive["targets"] = targets
        gltf_mesh["weights"] = [0.0] * len(targets)
        extras["targetNames"] = list(names)
    if mesh.source_vertex is not None:
        extras["sourceVertex"] = np.asarray(mesh.source_vertex, np.int64).tolist()
    extras.update(mesh.extras or {})
    if extras:
        gltf_mesh["extras"] = extras
    node = builder.add("nodes", {"name": name, "mesh": builder.add("meshes", gltf_mesh)})
    return node


def face_mesh_glb(mesh: FaceMesh, name: str = "face") -> bytes:
    """The whole .glb for one face mesh as bytes."""
    builder = GltfBuilder()
    node = add_face_mesh(builder, mesh, name)
    builder.doc["scenes"] = [{"nodes": [node]}]
    builder.doc["scene"] = 0
    return builder.to_glb()


def parts_glb(parts: list[tuple[str, FaceMesh]]) -> bytes:
    """One .glb of several named meshes: the first is the scene's root node, the others its
    children (so posing the root poses them all, e.g. head, eye_L, eye_R, teeth, tongue)."""
    builder = GltfBuilder()
    nodes = [add_face_mesh(builder, mesh, name) for name, mesh in parts]
    if len(nodes) > 1:
        builder.doc["nodes"][nodes[0]]["children"] = nodes[1:]
    builder.doc["scenes"] = [{"nodes": nodes[:1]}]
    builder.doc["scene"] = 0
    return builder.to_glb()


def _write_atomic(path: Path, data: bytes) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_glb(path: Path, mesh: FaceMesh, name: str = "face") -> None:
    """Write the .glb atomically (a temporary file beside it, then rename)."""
    _write_atomic(path, face_mesh_glb(mesh, name))


def write_parts_glb(path: Path, parts: list[tuple[str, FaceMesh]]) -> None:
    """Write parts_glb(parts) atomically."""
    _write_atomic(path, parts_glb(parts))
