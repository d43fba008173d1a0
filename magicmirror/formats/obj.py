"""Wavefront OBJ (+ MTL, + texture file name) for a face mesh; vertices written in metres, like the GLB."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from magicmirror.formats.glb import CM_TO_M


def obj_text(vertices: np.ndarray, triangles: np.ndarray, uv: np.ndarray | None = None,
             triangle_uv: np.ndarray | None = None, mtl_name: str | None = None,
             material: str = "face") -> str:
    """(n, 3) cm, (f, 3), optional (n_uv, 2) v up with (f, 3) uv triangles -> OBJ text (1-based)."""
    out = io.StringIO()
    out.write("# magicmirror face mesh, metres, +Y up, +Z towards the viewer\n")
    if mtl_name:
        out.write(f"mtllib {mtl_name}\nusemtl {material}\n")
    np.savetxt(out, np.asarray(vertices, np.float64) * CM_TO_M, fmt="v %.6f %.6f %.6f")
    f = np.asarray(triangles, np.int64) + 1
    if uv is not None and triangle_uv is not None:
        np.savetxt(out, np.asarray(uv, np.float64), fmt="vt %.6f %.6f")
        t = np.asarray(triangle_uv, np.int64) + 1
        np.savetxt(out, np.stack([f, t], axis=2).reshape(len(f), 6), fmt="f %d/%d %d/%d %d/%d")
    else:
        np.savetxt(out, f, fmt="f %d %d %d")
    return out.getvalue()


def mtl_text(material: str = "face", texture_file: str | None = None) -> str:
    lines = [f"newmtl {material}", "Ka 1.0 1.0 1.0", "Kd 0.85 0.72 0.64" if texture_file is None else "Kd 1.0 1.0 1.0",
             "Ks 0.0 0.0 0.0", "d 1.0", "illum 1"]
    if texture_file:
        lines.append(f"map_Kd {texture_file}")
    return "\n".join(lines) + "\n"


def write_obj(path: Path, vertices: np.ndarray, triangles: np.ndarray, uv: np.ndarray | None = None,
              triangle_uv: np.ndarray | None = None, texture_file: str | None = None) -> None:
    """Write PATH.obj and PATH.mtl beside it (the MTL names texture_file, relative, when given)."""
    path = Path(path)
    mtl = path.with_suffix(".mtl")
    for target, text in ((mtl, mtl_text(texture_file=texture_file)),
                         (path, obj_text(vertices, triangles, uv, triangle_uv, mtl.name))):
        tmp = target.with_name(target.name + ".part")
        tmp.write_text(text)
        os.replace(tmp, target)
