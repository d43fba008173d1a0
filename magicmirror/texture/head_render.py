"""Renders of a whole head (head, eyes, teeth, tongue): the parts merged into one mesh over one
stacked texture, drawn by texture.render. Model frame, cm; images (h, w, 3) uint8 RGB."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from magicmirror.texture.render import BACKGROUND, orbit_camera, render

HEAD_RENDER_YAWS = {"front": 0.0, "left": 40.0, "right": -40.0, "back": 180.0}
BAND_MAX = 512  # a small part's texture is stretched to the atlas width and at most this tall


@dataclass(frozen=True)
class TexturedMesh:
    """vertices (n, 3) cm; triangles (f, 3); corner_uv (f, 3, 2) v up; texture (h, w, 3) uint8."""

    vertices: np.ndarray
    triangles: np.ndarray
    corner_uv: np.ndarray
    texture: np.ndarray


def merge_meshes(meshes: Sequence[TexturedMesh]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One mesh over one texture: (vertices, triangles, uv (m, 2), triangle_uv (f, 3), texture),
    the textures stacked top to bottom at the widest one's width, then stretched square."""
    width = max(m.texture.shape[1] for m in meshes)
    bands = []
    for m in meshes:
        h, w = m.texture.shape[:2]
        height = h if w == width else min(BAND_MAX, max(4, round(h * width / w)))
        bands.append(cv2.resize(m.texture, (width, height), interpolation=cv2.INTER_LINEAR)
                     if (w, h) != (width, height) else m.texture)
    total = sum(b.shape[0] for b in bands)
    verts, tris, uvs, top, base = [], [], [], 0, 0
    for m, band in zip(meshes, bands, strict=True):
        h = band.shape[0]
        uv = np.asarray(m.corner_uv, np.float64).copy()
        # v up: the band's rows top..top+h map to v from 1 - top/total down to 1 - (top+h)/total.
        uv[..., 1] = 1.0 - (top + (1.0 - uv[..., 1]) * h) / total
        verts.append(m.vertices)
        tris.append(np.asarray(m.triangles) + base)
        uvs.append(uv.reshape(-1, 2))
        base += len(m.vertices)
        top += h
    uv = np.concatenate(uvs)
    side = max(width, total)  # texture.render samples square textures
    texture = cv2.resize(np.concatenate(bands), (side, side), interpolation=cv2.INTER_LINEAR)
    return np.concatenate(verts), np.concatenate(tris), uv, np.arange(len(uv)).reshape(-1, 3), texture


def render_head(meshes: Sequence[TexturedMesh], yaw_deg: float, pitch_deg: float = 0.0, size: int = 512,
                frame_vertices: np.ndarray | None = None, background=BACKGROUND) -> tuple[np.ndarray, np.ndarray]:
    """(image, mask) of the merged meshes from an orbit camera (texture.render.orbit_camera) framed
    on frame_vertices (default: all vertices)."""
    return render_merged(merge_meshes(meshes), yaw_deg, pitch_deg, size, frame_vertices, background)


def render_merged(merged, yaw_deg: float, pitch_deg: float = 0.0, size: int = 512,
                  frame_vertices: np.ndarray | None = None, background=BACKGROUND) -> tuple[np.ndarray, np.ndarray]:
    """render_head of merge_meshes' output, for several views of the same meshes (merged once)."""
    vertices, triangles, uv, triangle_uv, texture = merged
    framing = vertices if frame_vertices is None else frame_vertices
    camera = orbit_camera(np.asarray(framing, np.float64), yaw_deg, size, pitch_deg)
    return render(vertices, triangles, uv, triangle_uv, texture, camera, background=background)
