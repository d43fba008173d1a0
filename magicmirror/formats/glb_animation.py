"""Animated GLB of a vertex sequence (offline video jobs, `magicmirror translate`).

Input vertices are centimetres in the model frame (docs/conventions.md); formats.glb writes metres.
The sequence is stored compactly as morph-target animation: the frames' offsets from their mean are
factorized by SVD, the leading components become morph targets, and each frame's coefficients are
the animated morph weights (LINEAR interpolation between frames), with as few components as the
requested accuracy needs. three.js and Blender play weight animations of morph targets.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from magicmirror.formats.glb import FaceMesh, add_face_mesh, split_uv_seams
from magicmirror.formats.gltf_builder import GltfBuilder


def sequence_basis(frames: np.ndarray, tolerance_cm: float = 0.005, max_targets: int = 64
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F, n, 3) cm -> mean (n, 3), targets (k, n, 3), weights (F, k) with frames ≈ mean + w · targets;
    k is the smallest count whose worst vertex coordinate error is ≤ tolerance_cm (≤ max_targets)."""
    f, n, _ = frames.shape
    mean = frames.mean(0)
    d = (frames - mean).reshape(f, -1).astype(np.float64)
    u, s, vt = np.linalg.svd(d, full_matrices=False)
    k = 0
    for k in range(min(max_targets, len(s)) + 1):
        if np.abs((u[:, :k] * s[:k]) @ vt[:k] - d).max(initial=0.0) <= tolerance_cm:
            break
    return (mean.astype(np.float32), vt[:k].reshape(k, n, 3).astype(np.float32),
            (u[:, :k] * s[:k]).astype(np.float32))


def animated_glb(frames: np.ndarray, triangles: np.ndarray, fps: float, *, uv: np.ndarray | None = None,
                 triangle_uv: np.ndarray | None = None, texture: np.ndarray | None = None,
                 tolerance_cm: float = 0.005, name: str = "caricature") -> bytes:
    """(F, n, 3) cm frames, (f, 3) triangles -> .glb bytes with one weight animation.

    uv (n_uv, 2) v up with triangle_uv (f, 3) and texture (h, w, 3) uint8 RGB give a textured mesh."""
    frames = np.asarray(frames, np.float32)
    if frames.ndim != 3 or frames.shape[0] < 1 or frames.shape[2] != 3:
        raise ValueError(f"frames {frames.shape}: expected (F ≥ 1, n, 3)")
    if fps <= 0:
        raise ValueError("fps must be > 0")
    mean, targets, weights = sequence_basis(frames, tolerance_cm)
    tris = np.asarray(triangles)
    names = tuple(f"component_{i}" for i in range(len(targets)))
    if uv is not None and triangle_uv is not None:
        vertex_of, vuv, tris = split_uv_seams(tris, np.asarray(uv), np.asarray(triangle_uv))
        mesh = FaceMesh(mean[vertex_of], tris, targets[:, vertex_of], names, uv=vuv, texture=texture,
                        source_vertex=vertex_of)
    else:
        mesh = FaceMesh(mean, tris, targets, names)
    builder = GltfBuilder()
    node = add_face_mesh(builder, mesh, name)
    builder.doc["scenes"] = [{"nodes": [node]}]
    builder.doc["scene"] = 0
    if len(targets):
        times = np.arange(len(frames), dtype=np.float32) / np.float32(fps)
        sampler = {"input": builder.add_accessor(times, min_max=True),
                   "output": builder.add_accessor(weights.reshape(-1)), "interpolation": "LINEAR"}
        builder.add("animations", {"name": "performance", "samplers": [sampler],
                                   "channels": [{"sampler": 0, "target": {"node": node, "path": "weights"}}]})
        builder.doc["meshes"][0]["weights"] = [float(w) for w in weights[0]]
    return builder.to_glb()


def write_animated_glb(path: Path, frames: np.ndarray, triangles: np.ndarray, fps: float, **kwargs) -> Path:
    """Write animated_glb(...) atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(animated_glb(frames, triangles, fps, **kwargs))
    os.replace(tmp, path)
    return path
