"""The texture stage (paper Sec. 4.2-4.3): stylize every view, project it into UV space, choose a
view per texel by graph cut and Poisson-integrate the result into one complete texture map."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture.face_region import frontal_face_triangles
from magicmirror.texture.labeling import best_view_labels, graph_cut_labels, seam_energy
from magicmirror.texture.poisson import poisson_fuse
from magicmirror.texture.projection import TexelSurface, ViewSample, sample_view, texel_surface
from magicmirror.texture.style_spec import stylizer_from_spec
from magicmirror.texture.stylize import Stylizer
from magicmirror.texture.uv_layout import choose_layout

LABEL_GRID = 256        # the labeling is solved on this grid, then upsampled (time budget)
CROP_MARGIN = 0.12      # stylize only the face's bounding box plus this share of its size
MIN_VIEW_SHARE = 0.005  # a view counts as used when it gives this share of the face texels


@dataclass
class TextureResult:
    """texture (S, S, 3) uint8 RGB, row 0 at v = 1; labels (S, S) int16 view index per texel, -1
    unseen or outside the layout; best_view_labels (S, S) int16, the Eq. 5-only labeling;
    uv (n_uv, 2) float32 v up and triangle_uv (f, 3) int32, the layout used (the mesh's vertices
    and triangles are unchanged); uv_source "pack" | "xatlas"; views_used: view indices giving at
    least MIN_VIEW_SHARE of the face texels; fill_fraction: share of face-region texels some view
    sees (before Poisson fills the rest); seam_energy / seam_energy_best_view: Eq. 4 summed over
    the seams of the graph-cut / best-view labeling, at full texture resolution."""

    texture: np.ndarray
    labels: np.ndarray
    best_view_labels: np.ndarray
    uv: np.ndarray
    triangle_uv: np.ndarray
    uv_source: str
    views_used: list[int]
    fill_fraction: float
    seam_energy: float
    seam_energy_best_view: float
    face_mask: np.ndarray
    style: str = ""
    timings: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict:
        """JSON-ready figures for avatar.json and benchmarks."""
        return {"uv_source": self.uv_source, "views_used": self.views_used,
                "fill_fraction": round(self.fill_fraction, 5), "style": self.style,
                "seam_energy": round(self.seam_energy, 3),
                "seam_energy_best_view": round(self.seam_energy_best_view, 3),
                "size": int(self.texture.shape[0]),
                "timings_s": {k: round(v, 3) for k, v in self.timings.items()}}


def stylize_view(stylizer: Stylizer, image: np.ndarray, camera: ViewCamera,
                 vertices: np.ndarray) -> np.ndarray:
    """The image with the face's bounding box (plus margin) stylized; the rest is untouched."""
    pix, z = camera.project(vertices)
    pix = pix[z > 0]
    h, w = image.shape[:2]
    if pix.size == 0:
        return image
    lo, hi = pix.min(axis=0), pix.max(axis=0)
    pad = CROP_MARGIN * (hi - lo)
    x0, y0 = np.clip(np.floor(lo - pad).astype(int), 0, [w, h])
    x1, y1 = np.clip(np.ceil(hi + pad).astype(int), 0, [w, h])
    if x1 - x0 < 2 or y1 - y0 < 2:
        return image
    out = image.copy()
    crop = np.ascontiguousarray(image[y0:y1, x0:x1])
    styled = stylizer.stylize(crop)
    if styled.shape != crop.shape or styled.dtype != np.uint8:
        raise InputError(f"stylizer returned {styled.shape} {styled.dtype} for a {crop.shape} uint8 image")
    out[y0:y1, x0:x1] = styled
    return out


def _check_inputs(images, cameras, vertices, triangles, size):
    if len(images) != len(cameras) or not images:
        raise InputError(f"texture: {len(images)} images for {len(cameras)} cameras")
    for i, (img, cam) in enumerate(zip(images, cameras, strict=True)):
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise InputError(f"texture: view {i} is not an (h, w, 3) uint8 RGB image")
        if img.shape[:2] != (cam.height, cam.width):
            raise InputError(f"texture: view {i} is {img.shape[1]}x{img.shape[0]} but its camera "
                             f"is {cam.width}x{cam.height}")
    if vertices.ndim != 2 or vertices.shape[1] != 3 or triangles.ndim != 2 or triangles.shape[1] != 3:
        raise InputError("texture: vertices must be (n, 3) and triangles (f, 3)")
    if size < 64 or size > 8192:
        raise InputError(f"texture: size {size} outside 64..8192")


def _to_grid(surface: TexelSurface, samples: Sequence[ViewSample], grid: int):
    """Views on the labeling grid: colour (v, g, g, 3), score (v, g, g), visible (v, g, g)."""
    def down(a):
        return cv2.resize(a, (grid, grid), interpolation=cv2.INTER_AREA)
    colour = np.stack([down(surface.to_image(s.colour)) for s in samples])
    vis = np.stack([down(surface.to_image(s.visible.astype(np.float32))) for s in samples])
    score = np.stack([down(surface.to_image(s.score)) for s in samples])
    visible = vis >= 0.5
    return colour, np.where(visible, score / np.maximum(vis, 1e-6), 0.0), visible


def _upsample_labels(coarse: np.ndarray, fine_best: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """Nearest upsampling; texels whose upsampled view does not see them take the best view."""
    size = fine_best.shape[0]
    labels = cv2.resize(coarse, (size, size), interpolation=cv2.INTER_NEAREST).astype(np.int16)
    lab = np.maximum(labels, 0)
    ok = (labels >= 0) & np.take_along_axis(visible, lab[None].astype(np.int64), axis=0)[0]
    return np.where(ok, labels, fine_best).astype(np.int16)


def build_texture(images: list[np.ndarray], cameras: list[ViewCamera], vertices: np.ndarray,
                  triangles: np.ndarray, uv: np.ndarray | None = None,
                  triangle_uv: np.ndarray | None = None, style: str | Stylizer = "none",
                  seed: int = 0, size: int = 1024,
                  progress: Callable[[float], None] | None = None,
                  face_triangles: np.ndarray | None = None) -> TextureResult:
    """The caricature texture of a mesh from posed views.

    images: (h, w, 3) uint8 RGB, one per camera; cameras: ViewCamera (model frame -> OpenCV);
    vertices (n, 3) float cm model frame; triangles (f, 3) int counter-clockwise from outside;
    uv (n_uv, 2) in [0, 1] v up with triangle_uv (f, 3), or None for xatlas; style: a `--style`
    value (style_spec.py) or a Stylizer; size: texture side in texels; progress: called with 0..1;
    face_triangles (f,) bool: the face region for fill_fraction (default: the triangles seen from
    straight ahead, face_region.frontal_face_triangles; pass the face-oval version when landmarks
    are at hand).
    """
    report = progress or (lambda _f: None)
    vertices = np.asarray(vertices, np.float64)
    triangles = np.asarray(triangles, np.int64)
    _check_inputs(images, cameras, vertices, triangles, size)
    stylizer = stylizer_from_spec(style, seed) if isinstance(style, str) else style
    timings: dict[str, float] = {}
    t = time.perf_counter()
    layout = choose_layout(vertices, triangles, uv, triangle_uv)
    if face_triangles is None:
        face_triangles = frontal_face_triangles(vertices, triangles)
    surface = texel_surface(vertices, triangles, layout, size, face_triangles)
    timings["uv"] = time.perf_counter() - t
    report(0.1)
    samples, t_style = [], 0.0
    for i, (image, camera) in enumerate(zip(images, cameras, strict=True)):
        t0 = time.perf_counter()
        styled = stylize_view(stylizer, image, camera, vertices)
        t_style += time.perf_counter() - t0
        samples.append(sample_view(surface, styled, camera, vertices, triangles))
        report(0.1 + 0.5 * (i + 1) / len(images))
    timings["stylize"] = t_style
    timings["project"] = time.perf_counter() - t - timings["uv"] - t_style
    t = time.perf_counter()
    colour_full = np.stack([surface.to_image(s.colour) for s in samples])
    visible_full = np.stack([surface.mask(s.visible) for s in samples])
    score_full = np.stack([surface.to_image(s.score) for s in samples])
    best = best_view_labels(score_full, visible_full)
    grid = min(LABEL_GRID, size)
    coarse = graph_cut_labels(*_to_grid(surface, samples, grid))
    labels = _upsample_labels(coarse, best, visible_full)
    timings["labeling"] = time.perf_counter() - t
    report(0.8)
    t = time.perf_counter()
    face = surface.mask(surface.face)
    seen_face = face & (labels >= 0)
    template = np.median(colour_full[labels[seen_face], seen_face], axis=0) if seen_face.any() \
        else np.full(3, 0.75)
    texture = poisson_fuse(colour_full, labels, surface.mask(), template)
    timings["poisson"] = time.perf_counter() - t
    report(1.0)
    counts = np.bincount(labels[face & (labels >= 0)], minlength=len(images))
    n_face = max(int(face.sum()), 1)
    return TextureResult(
        texture=(texture * 255.0 + 0.5).astype(np.uint8), labels=labels, best_view_labels=best,
        uv=layout.uv, triangle_uv=layout.triangle_uv, uv_source=layout.source,
        views_used=[int(i) for i in np.flatnonzero(counts >= MIN_VIEW_SHARE * n_face)],
        fill_fraction=float(seen_face.sum() / n_face),
        seam_energy=seam_energy(labels, colour_full), seam_energy_best_view=seam_energy(best, colour_full),
        face_mask=face, style=style if isinstance(style, str) else type(style).__name__, timings=timings)
