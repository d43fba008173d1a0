"""Views into UV space: the surface point behind every texel, its visibility in a view (z-buffer),
the view's colour there (cv2.remap) and the view-angle term of Eq. 5.

Frames as in docs/conventions.md: vertices in cm, model frame; cameras map model to OpenCV camera.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture._projection_loops import view_texels
from magicmirror.texture.raster import rasterize
from magicmirror.texture.uv_layout import UVLayout, uv_to_pixels

ZBUFFER_SIZE = 512       # longest side of the visibility z-buffer, pixels
DEPTH_TOLERANCE = 0.012  # share of the mesh's bounding-box diagonal
MIN_COSINE = 0.2         # texels seen more grazing than ~78 degrees count as unseen: the photo
                         # squeezes them into a few pixels, smeared with whatever lies beside
DEPTH_EDGE_JUMP = 0.03   # a z-buffer step above this share of the diagonal is a depth edge ...
DEPTH_EDGE_PX = 2        # ... and texels within this many buffer pixels of it (or of the mesh's
                         # outline) count as unseen: registration errors put the background there
PERSON_LEVEL = 0.5       # person probability above which a pixel is the person
PERSON_MARGIN = 0.008    # and pixels within this share of the image's longest side of the
                         # mask's edge are left out (the mask is soft and a few pixels off)
CLIPPED = 250 / 255      # a channel at or above this is clipped (over-exposed)


@dataclass(frozen=True)
class TexelSurface:
    """The mesh surface behind each covered texel of a size x size map.

    index (m,) int64 flat texel index (row * size + col); triangle (m,) int32; points (m, 3)
    float64 cm, model frame; normals (m, 3) unit, interpolated vertex normals; face (m,) bool,
    texel of the face region; barycentric (m, 3) float32, the texel's weights of its triangle's corners.
    """

    size: int
    index: np.ndarray
    triangle: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    face: np.ndarray
    barycentric: np.ndarray | None = None

    def to_image(self, values: np.ndarray, fill=0) -> np.ndarray:
        """(m, ...) per-texel values -> (size, size, ...) map, `fill` elsewhere."""
        out = np.full((self.size * self.size,) + values.shape[1:], fill, dtype=values.dtype)
        out[self.index] = values
        return out.reshape((self.size, self.size) + values.shape[1:])

    def to_images(self, values: np.ndarray, fill=0) -> np.ndarray:
        """(v, m, ...) per-view per-texel values -> (v, size, size, ...) maps, `fill` elsewhere."""
        out = np.full((len(values), self.size * self.size) + values.shape[2:], fill, dtype=values.dtype)
        out[:, self.index] = values
        return out.reshape((len(values), self.size, self.size) + values.shape[2:])

    def mask(self, select: np.ndarray | None = None) -> np.ndarray:
        """(size, size) bool: covered texels (optionally only where select (m,) is true)."""
        return self.to_image(np.ones(len(self.index), bool) if select is None else select, False)


@dataclass(frozen=True)
class ViewSample:
    """One view in UV space: colour (m, 3) float32 RGB in [0, 1] sampled whether or not visible
    (0 outside the image); visible (m,) bool; score (m,) float32, Eq. 5's 2 - |n - d| in [0, 2];
    clipped (m,) bool, a channel over-exposed; pixel (m, 2) float32, the source pixel (x, y)."""

    colour: np.ndarray
    visible: np.ndarray
    score: np.ndarray
    clipped: np.ndarray | None = None
    pixel: np.ndarray | None = None


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(n, 3) unit area-weighted vertex normals (counter-clockwise triangles face outwards)."""
    p = vertices[triangles]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n = np.zeros_like(vertices, dtype=np.float64)
    for c in range(3):
        np.add.at(n, triangles[:, c], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def texel_surface(vertices: np.ndarray, triangles: np.ndarray, layout: UVLayout, size: int,
                  face_triangles: np.ndarray | None = None) -> TexelSurface:
    """Rasterize the layout in UV space and lift every covered texel onto the mesh.

    face_triangles: (f,) bool marking the face region (default: every triangle).
    """
    vertices = np.asarray(vertices, np.float64)
    raster = rasterize(uv_to_pixels(layout.uv, size), layout.triangle_uv, size, size, eps=1e-3)
    index = np.flatnonzero(raster.triangle.ravel() >= 0)
    tri = raster.triangle.ravel()[index]
    bary = raster.barycentric.reshape(-1, 3)[index].astype(np.float64)
    bary = np.clip(bary, 0.0, None)
    bary /= bary.sum(axis=1, keepdims=True)
    corners = triangles[tri]
    points = np.einsum("mc,mcd->md", bary, vertices[corners])
    normals = np.einsum("mc,mcd->md", bary, vertex_normals(vertices, triangles)[corners])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    face = np.ones(len(index), bool) if face_triangles is None else np.asarray(face_triangles, bool)[tri]
    return TexelSurface(size, index, tri, points, normals, face, bary.astype(np.float32))


def depth_buffer(vertices: np.ndarray, triangles: np.ndarray, camera: ViewCamera,
                 longest: int = ZBUFFER_SIZE) -> tuple[np.ndarray, float]:
    """((h', w') float32 depth in cm, +inf where empty; scale image px -> buffer px)."""
    scale = min(1.0, longest / max(camera.width, camera.height))
    w, h = max(1, round(camera.width * scale)), max(1, round(camera.height * scale))
    pix, z = camera.project(vertices)
    front = z > 1e-6
    keep = front[triangles].all(axis=1)
    return rasterize(pix * scale, triangles[keep], w, h, depth=z).depth, scale


def depth_edges(zbuf: np.ndarray, diag: float, outline: bool = True) -> np.ndarray:
    """(h', w') bool: z-buffer pixels near a depth step or (outline) the mesh's outline (zbuf float32 cm)."""
    finite = np.isfinite(zbuf)
    z = np.where(finite, zbuf, 0.0).astype(np.float32)
    kernel = np.ones((3, 3), np.uint8)
    far = cv2.dilate(np.where(finite, z, -np.inf).astype(np.float32), kernel)
    near = cv2.erode(np.where(finite, z, np.inf).astype(np.float32), kernel)
    with np.errstate(over="ignore", invalid="ignore"):  # +-inf beside empty pixels: not a step there
        step = finite & (far - near > DEPTH_EDGE_JUMP * diag)
    if outline:
        step |= finite & (cv2.erode(finite.astype(np.uint8), kernel) == 0)
    grow = np.ones((2 * DEPTH_EDGE_PX + 1,) * 2, np.uint8)
    return cv2.dilate(step.astype(np.uint8), grow) > 0


def person_support(person: np.ndarray) -> np.ndarray:
    """(h, w) bool: pixels safely inside the person, the (h, w) probability map eroded by the margin."""
    r = max(1, int(round(PERSON_MARGIN * max(person.shape))))
    inside = (np.asarray(person, np.float32) >= PERSON_LEVEL).astype(np.uint8)
    return cv2.erode(inside, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))) > 0


def sample_view(surface: TexelSurface, image: np.ndarray, camera: ViewCamera,
                vertices: np.ndarray, triangles: np.ndarray, person: np.ndarray | None = None) -> ViewSample:
    """Project one (h, w, 3) uint8 RGB view onto the texels: colour, visibility, Eq. 5.

    Visible: in the image, in front of the z-buffer, facing the camera by more than MIN_COSINE,
    away from depth steps, and either (with person, the view's (h, w) person probability) inside the
    person or (without) away from the mesh's outline.
    """
    vertices = np.asarray(vertices, np.float64)
    zbuf, scale = depth_buffer(vertices, triangles, camera)
    h, w = image.shape[:2]
    diag = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    # the mesh's outline is a depth edge only without a person mask: with one, the mask says whether
    # what lies there is the person (a face-only mesh ends on the person's own skin and hair)
    edges = depth_edges(zbuf, diag, outline=person is None)
    if person is not None:
        if person.shape != (h, w):
            raise InputError(f"texture: person mask {person.shape} does not match its {w}x{h} view")
        support = person_support(person)
    else:
        support = np.ones((h, w), bool)
    centre = -camera.R.T @ camera.t
    pix, visible, score = view_texels(np.ascontiguousarray(surface.points, np.float64),
                                      np.ascontiguousarray(surface.normals, np.float64),
                                      np.asarray(camera.R, np.float64), np.asarray(camera.t, np.float64),
                                      np.diag(camera.K)[:2].astype(np.float64), camera.K[:2, 2].astype(np.float64),
                                      np.asarray(centre, np.float64), w, h, np.ascontiguousarray(zbuf, np.float32),
                                      scale, np.ascontiguousarray(edges).view(np.uint8), DEPTH_TOLERANCE * diag,
                                      np.ascontiguousarray(support).view(np.uint8), MIN_COSINE)
    colour = _remap(image, pix)
    clipped = (colour[:, 0] >= CLIPPED) | (colour[:, 1] >= CLIPPED) | (colour[:, 2] >= CLIPPED)  # any(axis=1) is slow
    return ViewSample(colour, visible, score, clipped=clipped, pixel=pix.astype(np.float32))


REMAP_ROW = 1024  # texels are remapped as rows of this many "pixels" (cv2.remap's maps are 2-D)


def _remap(image: np.ndarray, pix: np.ndarray) -> np.ndarray:
    """Bilinear colours (m, 3) float32 in [0, 1] at pixel positions (m, 2); 0 outside the image."""
    m = len(pix)
    rows = -(-m // REMAP_ROW)
    maps = np.full((rows * REMAP_ROW, 2), -1.0, np.float32)
    maps[:m] = pix - 0.5
    maps = maps.reshape(rows, REMAP_ROW, 2)
    sampled = cv2.remap(image, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return sampled.reshape(-1, 3)[:m].astype(np.float32) / 255.0
