"""A minimal textured GLB (glTF 2.0 binary) writer: one mesh, one PBR material with the texture,
optional morph targets with names (mesh.extras.targetNames, as three.js and Blender read them).

Model-frame centimetres become glTF metres (x 0.01); glTF's UV origin is the image's top-left, so
v is flipped. Vertices are split where one vertex has several UVs (chart seams); morph-target
deltas follow the split.
"""

from __future__ import annotations

import json
import struct

import cv2
import numpy as np

_FLOAT, _UINT32 = 5126, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


def split_vertices(triangles: np.ndarray, triangle_uv: np.ndarray):
    """One glTF vertex per distinct (vertex, uv) corner pair.

    Returns (vertex index (k,), uv index (k,), new triangles (f, 3) into the k vertices).
    """
    pairs = np.stack([triangles.ravel(), triangle_uv.ravel()], axis=1).astype(np.int64)
    unique, inverse = np.unique(pairs, axis=0, return_inverse=True)
    return unique[:, 0], unique[:, 1], inverse.reshape(triangles.shape).astype(np.uint32)


def encode_glb(vertices: np.ndarray, triangles: np.ndarray, uv: np.ndarray, triangle_uv: np.ndarray,
               texture: np.ndarray, deltas: np.ndarray | None = None,
               names: list[str] | None = None) -> bytes:
    """GLB bytes. vertices (n, 3) cm model frame; triangles (f, 3); uv (n_uv, 2) v up with
    triangle_uv (f, 3); texture (S, S, 3) uint8 RGB; deltas (k, n, 3) cm morph targets, names (k,)."""
    from magicmirror.texture.projection import vertex_normals

    vid, uid, faces = split_vertices(np.asarray(triangles), np.asarray(triangle_uv))
    pos = (np.asarray(vertices, np.float64)[vid] * 0.01).astype(np.float32)
    nrm = vertex_normals(np.asarray(vertices, np.float64), np.asarray(triangles))[vid].astype(np.float32)
    tex = np.stack([uv[uid, 0], 1.0 - uv[uid, 1]], axis=1).astype(np.float32)
    ok, png = cv2.imencode(".png", cv2.cvtColor(texture, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("texture could not be encoded as PNG")
    blobs: list[bytes] = []
    views: list[dict] = []
    accessors: list[dict] = []

    def add_view(data: bytes, target: int | None = None) -> int:
        offset = sum(len(b) for b in blobs)
        blobs.append(data + b"\0" * (-len(data) % 4))
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target:
            view["target"] = target
        views.append(view)
        return len(views) - 1

    def add_accessor(array: np.ndarray, kind: str, component: int, target: int, bounds: bool = False) -> int:
        acc = {"bufferView": add_view(array.tobytes(), target), "componentType": component,
               "count": int(array.shape[0]), "type": kind}
        if bounds:
            acc["min"] = array.min(axis=0).tolist()
            acc["max"] = array.max(axis=0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    attributes = {"POSITION": add_accessor(pos, "VEC3", _FLOAT, _ARRAY_BUFFER, True),
                  "NORMAL": add_accessor(nrm, "VEC3", _FLOAT, _ARRAY_BUFFER),
                  "TEXCOORD_0": add_accessor(tex, "VEC2", _FLOAT, _ARRAY_BUFFER)}
    indices = add_accessor(faces.reshape(-1), "SCALAR", _UINT32, _ELEMENT_ARRAY_BUFFER)
    primitive = {"attributes": attributes, "indices": indices, "material": 0}
    mesh: dict = {"name": "face", "primitives": [primitive]}
    if deltas is not None and len(deltas):
        targets = [{"POSITION": add_accessor((np.asarray(d, np.float64)[vid] * 0.01).astype(np.float32),
                                             "VEC3", _FLOAT, _ARRAY_BUFFER, True)} for d in deltas]
        primitive["targets"] = targets
        mesh["weights"] = [0.0] * len(targets)
        mesh["extras"] = {"targetNames": list(names or [f"target_{i}" for i in range(len(targets))])}
    image_view = add_view(png.tobytes())
    gltf = {
        "asset": {"version": "2.0", "generator": "magicmirror.texture"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "face"}],
        "meshes": [mesh],
        "materials": [{"name": "caricature", "pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.8}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}],
        "images": [{"bufferView": image_view, "mimeType": "image/png"}],
        "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": sum(len(b) for b in blobs)}],
    }
    body = json.dumps(gltf, separators=(",", ":")).encode()
    body += b" " * (-len(body) % 4)
    binary = b"".join(blobs)
    total = 12 + 8 + len(body) + 8 + len(binary)
    return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(body), 0x4E4F534A)
            + body + struct.pack("<II", len(binary), 0x004E4942) + binary)
