"""What the drawn styles know about the face in UV space: the landmark contours (eyes, lash lines,
brows, lips, nose wings) as strokes, the brows as filled shapes, the mesh's creases (concave
curvature: eye sockets, nose wings, the lip line) and the surface normals for shading.

The contours are MediaPipe face-mesh landmark chains (the published FACEMESH_* edge sets, Apache-2.0,
joined into polylines); they are drawn wherever the mesh carries the landmarks, so the lines sit on
the geometry whatever the photos show. The inner lip chains are not drawn: on a mesh with a mouth
opening their landmarks fall on either lip's inner surface and the line zig-zags between them.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp

from magicmirror.texture.projection import TexelSurface, vertex_normals
from magicmirror.texture.uv_layout import UVLayout, uv_to_pixels

# (landmark chain, stroke weight in [0, 1], width in texels at 1024): weight scales the ink.
CONTOURS: tuple[tuple[tuple[int, ...], float, float], ...] = (
    ((33, 246, 161, 160, 159, 158, 157, 173, 133), 1.0, 3.2),        # right upper lid: the lash line
    ((263, 466, 388, 387, 386, 385, 384, 398, 362), 1.0, 3.2),       # left upper lid
    ((33, 7, 163, 144, 145, 153, 154, 155, 133), 0.55, 1.6),         # right lower lid
    ((263, 249, 390, 373, 374, 380, 381, 382, 362), 0.55, 1.6),      # left lower lid
    ((61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291), 0.6, 2.0),   # upper lip outline
    ((61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291), 0.45, 1.6),  # lower lip outline
    ((97, 98, 64, 48, 115), 0.6, 1.8),                               # right nose wing
    ((326, 327, 294, 278, 344), 0.6, 1.8),                           # left nose wing
    ((97, 2, 326), 0.45, 1.4),                                       # under the nose tip
)
BROWS: tuple[tuple[tuple[int, ...], tuple[int, ...]], ...] = (
    ((46, 53, 52, 65, 55), (70, 63, 105, 66, 107)),          # right brow: lower and upper edge
    ((276, 283, 282, 295, 285), (300, 293, 334, 296, 336)),  # left brow
)
CREASE_LO, CREASE_HI = 0.06, 0.15  # concavity (Laplacian along the normal / edge length) -> crease 0..1
SMOOTHING = 3  # umbrella steps on the mesh before and after measuring the concavity


@dataclass(frozen=True)
class TextureGuides:
    """The drawn styles' maps, all (S, S): covered bool (texels of the layout); face bool (face
    region); normals (S, S, 3) float32 unit, model frame, +Z in the gutters; strokes float32
    in [0, 1], ink of the landmark contours; brows float32 in [0, 1]; creases float32 in [0, 1]."""

    covered: np.ndarray
    face: np.ndarray
    normals: np.ndarray
    strokes: np.ndarray
    brows: np.ndarray
    creases: np.ndarray


def _barycentric(surface: TexelSurface, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(m, 3) barycentric coordinates of each texel's surface point in its triangle."""
    a, b, c = (vertices[triangles[surface.triangle, k]] for k in range(3))
    v0, v1, v2 = b - a, c - a, surface.points - a
    d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
    d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
    den = np.maximum(d00 * d11 - d01 * d01, 1e-18)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.stack([1.0 - v - w, v, w], axis=1)


def _umbrella(n: int, triangles: np.ndarray) -> sp.csr_matrix:
    """(n, n) row-normalised vertex adjacency: x -> mean of each vertex's neighbours."""
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    e = np.concatenate([e, e[:, ::-1]])
    adj = sp.csr_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    adj.data[:] = 1.0
    return sp.diags(1.0 / np.maximum(np.asarray(adj.sum(axis=1)).ravel(), 1.0)) @ adj


def vertex_concavity(vertices: np.ndarray, triangles: np.ndarray, smoothing: int = SMOOTHING) -> np.ndarray:
    """(n,) the umbrella Laplacian along the vertex normal over the mean edge length: > 0 in valleys.

    Measured on a copy smoothed by `smoothing` umbrella steps, and smoothed as much itself: the
    refined mesh's fine displacements would otherwise speckle the creases."""
    mean = _umbrella(len(vertices), triangles)
    smooth = np.asarray(vertices, np.float64)
    for _ in range(smoothing):
        smooth = 0.5 * smooth + 0.5 * (mean @ smooth)
    value = ((mean @ smooth - smooth) * vertex_normals(smooth, triangles)).sum(1)
    for _ in range(smoothing):
        value = 0.5 * value + 0.5 * (mean @ value)
    return value / max(_mean_edge(smooth, triangles), 1e-9)


def _mean_edge(vertices: np.ndarray, triangles: np.ndarray) -> float:
    """Mean edge length of the mesh, cm."""
    p = vertices[triangles]
    return float(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2).mean())


def landmark_uv(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray,
                layout: UVLayout) -> np.ndarray:
    """(k, 3) points on the mesh -> (k, 2) UV: the closest point on the triangles around the nearest vertex."""
    near = np.argmin(((points[:, None] - vertices[None]) ** 2).sum(-1), axis=1)
    out = np.zeros((len(points), 2))
    for i, (p, v) in enumerate(zip(points, near, strict=True)):
        tris = np.flatnonzero((triangles == v).any(axis=1))
        a, b, c = (vertices[triangles[tris, k]] for k in range(3))
        v0, v1, v2 = b - a, c - a, p - a
        d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
        d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
        den = np.maximum(d00 * d11 - d01 * d01, 1e-18)
        bv, bw = (d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den
        bary = np.clip(np.stack([1 - bv - bw, bv, bw], 1), 0, None)
        bary /= np.maximum(bary.sum(1, keepdims=True), 1e-12)
        closest = np.einsum("tc,ctd->td", bary, np.stack([a, b, c]))
        best = int(np.argmin(((closest - p) ** 2).sum(1)))
        out[i] = bary[best] @ layout.uv[layout.triangle_uv[tris[best]]]
    return out


def _draw_landmarks(landmarks: np.ndarray, vertices, triangles, layout: UVLayout, size: int):
    """(strokes, brows) (S, S) float32 maps of the landmark contours drawn in UV space."""
    ids = sorted({i for chain, _, _ in CONTOURS for i in chain} | {i for pair in BROWS for c in pair for i in c})
    uv = dict(zip(ids, uv_to_pixels(landmark_uv(landmarks[ids], vertices, triangles, layout), size),
                  strict=True))
    shift = 4  # cv2 fixed-point bits: sub-texel line positions
    scale = size / 1024.0
    strokes = np.zeros((size, size), np.float32)
    for chain, weight, width in CONTOURS:
        pts = np.round((np.array([uv[i] for i in chain]) - 0.5) * (1 << shift)).astype(np.int32)
        layer = np.zeros((size, size), np.uint8)  # anti-aliased lines need 8-bit images
        cv2.polylines(layer, [pts], False, 255, max(1, round(width * scale)), cv2.LINE_AA, shift)
        strokes = np.maximum(strokes, weight / 255.0 * layer)
    brows = np.zeros((size, size), np.uint8)
    for lower, upper in BROWS:
        poly = np.array([uv[i] for i in (*lower, *upper[::-1])]) - 0.5
        cv2.fillPoly(brows, [np.round(poly * (1 << shift)).astype(np.int32)], 255, cv2.LINE_AA, shift)
    return strokes, cv2.GaussianBlur(brows.astype(np.float32) / 255.0, (0, 0), 1.5 * scale)


def texture_guides(surface: TexelSurface, vertices: np.ndarray, triangles: np.ndarray, layout: UVLayout,
                   landmarks: np.ndarray | None) -> TextureGuides:
    """The guides for a texture of the surface's size; landmarks (468, 3) cm on the mesh, or None."""
    size = surface.size
    covered = surface.mask()
    normals = surface.to_image(surface.normals.astype(np.float32))
    normals[~covered] = (0.0, 0.0, 1.0)  # gutters: facing the front (never rendered)
    bary = surface.barycentric if surface.barycentric is not None else _barycentric(surface, vertices, triangles)
    concave = (bary * vertex_concavity(vertices, triangles)[triangles[surface.triangle]]).sum(1)
    creases = np.clip((concave - CREASE_LO) / (CREASE_HI - CREASE_LO), 0.0, 1.0).astype(np.float32)
    creases = surface.to_image(creases)
    if landmarks is None:
        strokes = brows = np.zeros((size, size), np.float32)
    else:
        strokes, brows = _draw_landmarks(np.asarray(landmarks, np.float64), vertices, triangles, layout, size)
    return TextureGuides(covered, surface.mask(surface.face), normals, strokes * covered, brows * covered,
                         creases)
