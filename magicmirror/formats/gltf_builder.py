"""A small glTF 2.0 document builder writing binary .glb (one buffer, 4-byte aligned views).

Reusable: the face-mesh writer (glb.py) adds a mesh with morph targets; an animation writer can add
time and weight accessors (add_accessor) and an `animations` entry to `doc`, then call to_glb().
"""

from __future__ import annotations

import json
import struct

import numpy as np

FLOAT, UINT32 = 5126, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
_DTYPES = {FLOAT: np.float32, UINT32: np.uint32}


class GltfBuilder:
    """Accumulates the JSON document (`doc`) and the binary buffer; to_glb() serializes both."""

    def __init__(self, generator: str = "magicmirror"):
        self.doc: dict = {"asset": {"version": "2.0", "generator": generator}, "buffers": [],
                          "bufferViews": [], "accessors": []}
        self._chunks: list[bytes] = []
        self._length = 0

    @classmethod
    def from_glb(cls, data: bytes) -> GltfBuilder:
        """A builder holding an existing .glb's document and binary chunk, to add to (e.g. an
        animation) and write again; ValueError when it is not a GLB 2.0 with one buffer."""
        doc, binary = parse_glb(data)
        if len(doc.get("buffers", [])) > 1 or any(b.get("uri") for b in doc.get("buffers", [])):
            raise ValueError("only a GLB with its one embedded buffer can be extended")
        builder = cls()
        builder.doc = {**doc, "bufferViews": doc.get("bufferViews", []), "accessors": doc.get("accessors", [])}
        padded = binary + b"\0" * ((-len(binary)) % 4)
        builder._chunks, builder._length = [padded], len(padded)
        return builder

    def overwrite_accessor(self, index: int, array: np.ndarray) -> None:
        """Replace the data of float accessor `index` (tightly packed, as this builder writes) by an
        array of the same shape; min/max, where present, follow."""
        acc = self.doc["accessors"][index]
        a = np.ascontiguousarray(array, dtype=_DTYPES[acc["componentType"]])
        width = {v: k for k, v in _TYPES.items()}[acc["type"]]
        if a.shape not in ((acc["count"], width), (acc["count"],) if width == 1 else ()):
            raise ValueError(f"accessor {index} holds {acc['count']}×{width}, not {a.shape}")
        if "bufferView" not in acc:  # a zero or sparse accessor (add_sparse_accessor) becomes a dense one
            if "sparse" not in acc and not a.any():
                return
            acc.pop("sparse", None)
            acc["bufferView"] = self.add_buffer_view(a.tobytes(), ARRAY_BUFFER)
            if "min" in acc:
                flat = a.reshape(acc["count"], width)
                acc["min"], acc["max"] = [float(x) for x in flat.min(0)], [float(x) for x in flat.max(0)]
            return
        start = self.doc["bufferViews"][acc["bufferView"]].get("byteOffset", 0) + acc.get("byteOffset", 0)
        binary = bytearray(b"".join(self._chunks))
        binary[start:start + a.nbytes] = a.tobytes()
        self._chunks = [bytes(binary)]
        if "min" in acc:
            flat = a.reshape(acc["count"], width)
            acc["min"], acc["max"] = [float(x) for x in flat.min(0)], [float(x) for x in flat.max(0)]

    def add_buffer_view(self, data: bytes, target: int | None = None) -> int:
        """Append raw bytes as a bufferView (padded to 4 bytes); returns its index."""
        view = {"buffer": 0, "byteOffset": self._length, "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        pad = (-len(data)) % 4
        self._chunks.append(data + b"\0" * pad)
        self._length += len(data) + pad
        self.doc["bufferViews"].append(view)
        return len(self.doc["bufferViews"]) - 1

    def add_accessor(self, array: np.ndarray, component: int = FLOAT, target: int | None = None,
                     min_max: bool = False) -> int:
        """(count,) or (count, k) array -> accessor index; min_max writes bounds (required for POSITION
        and for animation input times)."""
        a = np.ascontiguousarray(array, dtype=_DTYPES[component])
        width = 1 if a.ndim == 1 else a.shape[1]
        acc = {"bufferView": self.add_buffer_view(a.tobytes(), target), "componentType": component,
               "count": int(a.shape[0]), "type": _TYPES[width]}
        if min_max:
            flat = a.reshape(len(a), width)
            acc["min"] = [float(x) for x in flat.min(axis=0)] if len(a) else [0.0] * width
            acc["max"] = [float(x) for x in flat.max(axis=0)] if len(a) else [0.0] * width
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def add_sparse_accessor(self, array: np.ndarray, zero_below: float = 0.0) -> int:
        """(count, 3) float array, mostly zero rows (a local morph target) -> accessor index: no
        bufferView (glTF: zeros) and, for the rows with a component above zero_below in size, a
        sparse substitution (indices UNSIGNED_INT, increasing; the other rows become 0), or dense
        when that is no smaller. min/max are written."""
        a = np.ascontiguousarray(array, dtype=np.float32)
        rows = np.flatnonzero(np.abs(a).max(axis=1, initial=0.0) > zero_below).astype(np.uint32)
        if len(rows) * (4 + 4 * a.shape[1]) >= a.nbytes:
            return self.add_accessor(a, target=ARRAY_BUFFER, min_max=True)
        kept = np.zeros_like(a)
        kept[rows] = a[rows]
        a = kept
        acc = {"componentType": FLOAT, "count": int(a.shape[0]), "type": _TYPES[a.shape[1]],
               "min": [float(x) for x in a.min(axis=0)] if len(a) else [0.0] * a.shape[1],
               "max": [float(x) for x in a.max(axis=0)] if len(a) else [0.0] * a.shape[1]}
        if len(rows):
            acc["sparse"] = {"count": int(len(rows)),
                             "indices": {"bufferView": self.add_buffer_view(rows.tobytes()), "componentType": UINT32},
                             "values": {"bufferView": self.add_buffer_view(a[rows].tobytes())}}
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def add_png_texture(self, png: bytes) -> int:
        """An embedded PNG image with a linear, repeating sampler; returns the texture index."""
        image = {"bufferView": self.add_buffer_view(png), "mimeType": "image/png"}
        self.doc.setdefault("images", []).append(image)
        self.doc.setdefault("samplers", []).append({"magFilter": 9729, "minFilter": 9987,
                                                    "wrapS": 33071, "wrapT": 33071})
        self.doc.setdefault("textures", []).append({"source": len(self.doc["images"]) - 1,
                                                    "sampler": len(self.doc["samplers"]) - 1})
        return len(self.doc["textures"]) - 1

    def add(self, kind: str, item: dict) -> int:
        """Append an item to a top-level array (meshes, nodes, materials, animations...); its index."""
        self.doc.setdefault(kind, []).append(item)
        return len(self.doc[kind]) - 1

    def to_glb(self) -> bytes:
        binary = b"".join(self._chunks)
        self.doc["buffers"] = [{"byteLength": len(binary)}]
        doc = {k: v for k, v in self.doc.items() if v != [] or k == "buffers"}
        text = json.dumps(doc, separators=(",", ":")).encode()
        text += b" " * ((-len(text)) % 4)
        total = 12 + 8 + len(text) + 8 + len(binary)
        return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(text), 0x4E4F534A) + text
                + struct.pack("<II", len(binary), 0x004E4942) + binary)


def parse_glb(data: bytes) -> tuple[dict, bytes]:
    """A .glb's bytes -> (JSON document, binary chunk); ValueError when it is not a GLB 2.0."""
    magic, version, total = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67 or version != 2 or total != len(data):
        raise ValueError("not a glTF 2.0 binary")
    n_json, kind = struct.unpack_from("<II", data, 12)
    if kind != 0x4E4F534A:
        raise ValueError("first GLB chunk is not JSON")
    doc = json.loads(data[20:20 + n_json])
    rest = 20 + n_json
    binary = b""
    if rest < len(data):
        n_bin, kind = struct.unpack_from("<II", data, rest)
        binary = data[rest + 8:rest + 8 + n_bin]
    return doc, binary


def read_accessor(doc: dict, binary: bytes, index: int) -> np.ndarray:
    """The array behind accessor `index` of a parsed GLB (tightly packed views, as GltfBuilder writes)."""
    acc = doc["accessors"][index]
    width = {v: k for k, v in _TYPES.items()}[acc["type"]]
    dtype = _DTYPES[acc["componentType"]]
    if "bufferView" in acc:
        view = doc["bufferViews"][acc["bufferView"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        a = np.frombuffer(binary, dtype, acc["count"] * width, start)
    else:
        a = np.zeros(acc["count"] * width, dtype)
    if "sparse" in acc:
        sparse = acc["sparse"]

        def view_at(ref, kind, count):
            v = doc["bufferViews"][ref["bufferView"]]
            return np.frombuffer(binary, kind, count, v.get("byteOffset", 0) + ref.get("byteOffset", 0))

        rows = view_at(sparse["indices"], {5121: np.uint8, 5123: np.uint16, 5125: np.uint32}[
            sparse["indices"]["componentType"]], sparse["count"])
        a = a.reshape(acc["count"], width).copy()
        a[rows.astype(np.int64)] = view_at(sparse["values"], dtype, sparse["count"] * width).reshape(-1, width)
        a = a.ravel()
    return a.reshape(acc["count"], width) if width > 1 else a
