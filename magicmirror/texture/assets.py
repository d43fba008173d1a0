"""Writes the texture stage's files into an avatar folder (the file edge of magicmirror.texture):
texture.png, labels.png (view per texel, seams in cyan as in the paper's Fig. 2), labels.npy (the
same as uint8 for programs: view index, 254 filled, 255 none; TextureResult.labels_u8), renders of the
textured mesh from the front, left and right, and regular.glb (mesh, texture, morph targets)
with magicmirror.formats' GLB writer."""

from __future__ import annotations

import io
from pathlib import Path

import cv2
import numpy as np

from magicmirror.formats.glb import FaceMesh, split_uv_seams, write_glb
from magicmirror.texture.build import TextureResult
from magicmirror.texture.render import RENDER_YAWS, orbit_camera, render

# One colour per view (RGB); unseen texels stay black.
VIEW_COLOURS = np.array([(230, 80, 70), (80, 170, 90), (70, 110, 220), (230, 190, 60), (170, 90, 200),
                         (60, 190, 200), (240, 140, 40), (150, 150, 150)], np.uint8)
SEAM_COLOUR = (0, 255, 255)
RENDER_SIZE = 512


def seam_mask(labels: np.ndarray) -> np.ndarray:
    """(h, w) bool: seen texels with a seen 4-neighbour of another label."""
    seam = np.zeros(labels.shape, bool)
    for a, b in (((slice(None), slice(1, None)), (slice(None), slice(None, -1))),
                 ((slice(1, None), slice(None)), (slice(None, -1), slice(None)))):
        diff = (labels[a] != labels[b]) & (labels[a] >= 0) & (labels[b] >= 0)
        seam[a] |= diff
        seam[b] |= diff
    return seam


def labels_image(labels: np.ndarray, texture: np.ndarray | None = None) -> np.ndarray:
    """(h, w, 3) uint8 RGB picture of a labeling: view colours (blended with the texture if
    given), seams drawn in cyan (thickened to stay visible when the image is scaled down)."""
    out = np.zeros(labels.shape + (3,), np.uint8)
    seen = labels >= 0
    out[seen] = VIEW_COLOURS[labels[seen] % len(VIEW_COLOURS)]
    if texture is not None:
        out[seen] = (0.55 * out[seen] + 0.45 * texture[seen]).astype(np.uint8)
    width = max(1, labels.shape[0] // 512)
    seam = cv2.dilate(seam_mask(labels).astype(np.uint8), np.ones((width, width), np.uint8)) > 0
    out[seam] = SEAM_COLOUR
    return out


def renders(result: TextureResult, vertices: np.ndarray, triangles: np.ndarray,
            size: int = RENDER_SIZE) -> dict[str, np.ndarray]:
    """{"front" | "left" | "right": (size, size, 3) uint8 RGB} renders of the textured mesh."""
    return {name: render(vertices, triangles, result.uv, result.triangle_uv, result.texture,
                         orbit_camera(np.asarray(vertices, np.float64), yaw, size))[0]
            for name, yaw in RENDER_YAWS.items()}


def _write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    tmp.replace(path)


def _png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("image could not be encoded as PNG")
    return buf.tobytes()


def write_texture_files(out_dir: Path, result: TextureResult) -> list[str]:
    """Write texture.png, labels.png and labels.npy into out_dir; returns the file names written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    np.save(buf, result.labels_u8(), allow_pickle=False)
    files = {"texture.png": _png(result.texture),
             "labels.png": _png(labels_image(result.labels, result.texture)),
             "labels.npy": buf.getvalue()}
    for name, data in files.items():
        _write(out_dir / name, data)
    return list(files)


def write_texture_assets(out_dir: Path, result: TextureResult, vertices: np.ndarray,
                         triangles: np.ndarray, deltas: np.ndarray | None = None,
                         names: list[str] | None = None) -> list[str]:
    """write_texture_files, plus the face's renders and its textured regular.glb; returns the file
    names written.

    vertices (n, 3) cm model frame (b0); triangles (f, 3); deltas (k, n, 3) cm blendshape offsets
    b_i - b0 with their ARKit names, stored as GLB morph targets (None: a static mesh).
    """
    out_dir = Path(out_dir)
    written = write_texture_files(out_dir, result)
    for name, image in renders(result, vertices, triangles).items():
        _write(out_dir / f"render_{name}.png", _png(image))
        written.append(f"render_{name}.png")
    vertex_of, uv, tri = split_uv_seams(np.asarray(triangles), result.uv, result.triangle_uv)
    vertices = np.asarray(vertices, np.float64)
    deltas = np.zeros((0,) + vertices.shape) if deltas is None else np.asarray(deltas)
    write_glb(out_dir / "regular.glb", FaceMesh(vertices[vertex_of], tri, deltas[:, vertex_of],
                                                tuple(names or ()), uv=uv, texture=result.texture,
                                                source_vertex=vertex_of))
    return [*written, "regular.glb"]
