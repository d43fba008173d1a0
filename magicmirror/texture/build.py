"""The texture stage (paper Sec. 4.2-4.3): project every photo into UV space (person pixels only),
harmonize the views' exposure and colour, reject samples the other views contradict, choose a view
per texel by graph cut, Poisson-integrate one photo texture and stylize it once (stylizing after
fusion means the views' labels can never show as patches of different style)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture.face_region import frontal_face_triangles
from magicmirror.texture.harmonize import (
    apply_gains,
    consensus_outliers,
    gain_images,
    overlap_delta_e,
    reference_view,
    solve_gains,
)
from magicmirror.texture.labeling import best_view_labels, graph_cut_labels, seam_energy
from magicmirror.texture.lineart import TextureGuides, texture_guides
from magicmirror.texture.poisson import poisson_fuse
from magicmirror.texture.projection import TexelSurface, sample_view, texel_surface
from magicmirror.texture.style_spec import stylizer_from_spec
from magicmirror.texture.stylize import Stylizer
from magicmirror.texture.uv_layout import choose_layout

LABEL_GRID = 256        # the labeling is solved on this grid, then upsampled (time budget)
MIN_VIEW_SHARE = 0.005  # a view counts as used when it gives this share of the face texels
FIT_GRID = 128          # gains and occluders are found on this grid of area-averaged texels
LABEL_FILLED, LABEL_NONE = 254, 255  # labels_u8: texels no view sees (Poisson-filled), outside the layout


@dataclass
class TextureResult:
    """texture (S, S, 3) uint8 RGB, row 0 at v = 1; labels (S, S) int16 view index per texel, -1
    unseen or outside the layout; best_view_labels (S, S) int16, the Eq. 5-only labeling;
    uv (n_uv, 2) float32 v up and triangle_uv (f, 3) int32, the layout used (the mesh's vertices
    and triangles are unchanged); uv_source "pack" | "xatlas"; views_used: view indices giving at
    least MIN_VIEW_SHARE of the face texels; fill_fraction: share of face-region texels some view
    sees (before Poisson fills the rest); seam_energy / seam_energy_best_view: Eq. 4 summed over
    the seams of the graph-cut / best-view labeling, at full texture resolution; photo_texture
    (S, S, 3) uint8, the fused texture before stylization; covered (S, S) bool, texels of the
    layout; gains (v, 3, g, g) the views' log-gain lattices over UV (harmonize.py); overlap_delta_e: mean
    Lab distance between overlapping views (on the FIT_GRID grid) before / after harmonization;
    rejected: samples left out per reason; source_pixel (S, S, 2) float32 (x, y) pixel of the
    winning view each texel's colour came from, NaN where none; guides: the line-art maps the
    stylizer used (restyle() draws another style from the same photo texture)."""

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
    photo_texture: np.ndarray | None = None
    covered: np.ndarray | None = None
    gains: np.ndarray | None = None
    overlap_delta_e: tuple[float, float] = (0.0, 0.0)
    rejected: dict[str, int] = field(default_factory=dict)
    source_pixel: np.ndarray | None = None
    guides: TextureGuides | None = None

    def labels_u8(self) -> np.ndarray:
        """(S, S) uint8 for labels.npy: the winning view, LABEL_FILLED where no view sees the texel
        (Poisson-filled), LABEL_NONE outside the layout."""
        out = np.full(self.labels.shape, LABEL_NONE, np.uint8)
        out[self.covered if self.covered is not None else self.labels >= 0] = LABEL_FILLED
        seen = self.labels >= 0
        out[seen] = self.labels[seen].astype(np.uint8)
        return out

    def summary(self) -> dict:
        """JSON-ready figures for avatar.json and benchmarks."""
        return {"uv_source": self.uv_source, "views_used": self.views_used,
                "fill_fraction": round(self.fill_fraction, 5), "style": self.style,
                "seam_energy": round(self.seam_energy, 3),
                "seam_energy_best_view": round(self.seam_energy_best_view, 3),
                "overlap_delta_e_before_after": [round(x, 3) for x in self.overlap_delta_e],
                "rejected_samples": self.rejected,
                "size": int(self.texture.shape[0]),
                "timings_s": {k: round(v, 3) for k, v in self.timings.items()}}


def _check_inputs(images, cameras, vertices, triangles, size, person_masks):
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
    if person_masks is not None and len(person_masks) != len(images):
        raise InputError(f"texture: {len(person_masks)} person masks for {len(images)} images")


def build_texture(images: list[np.ndarray], cameras: list[ViewCamera], vertices: np.ndarray,
                  triangles: np.ndarray, uv: np.ndarray | None = None,
                  triangle_uv: np.ndarray | None = None, style: str | Stylizer = "none",
                  seed: int = 0, size: int = 1024,
                  progress: Callable[[float], None] | None = None,
                  face_triangles: np.ndarray | None = None,
                  person_masks: Sequence[np.ndarray] | None = None,
                  landmarks: np.ndarray | None = None) -> TextureResult:
    """The caricature texture of a mesh from posed views.

    images: (h, w, 3) uint8 RGB, one per camera; cameras: ViewCamera (model frame -> OpenCV);
    vertices (n, 3) float cm model frame; triangles (f, 3) int counter-clockwise from outside;
    uv (n_uv, 2) in [0, 1] v up with triangle_uv (f, 3), or None for xatlas; style: a `--style`
    value (style_spec.py) or a Stylizer; size: texture side in texels; progress: called with 0..1;
    face_triangles (f,) bool: the face region for fill_fraction (default: the triangles seen from
    straight ahead, face_region.frontal_face_triangles; pass the face-oval version when landmarks
    are at hand); person_masks: per view (h, w) float person probability (perception.segmentation),
    None to trust every pixel; landmarks (468, 3) cm on the mesh (FaceModel.landmark_vertices) for
    the line art, None to draw image edges only.
    """
    report = progress or (lambda _f: None)
    vertices = np.asarray(vertices, np.float64)
    triangles = np.asarray(triangles, np.int64)
    _check_inputs(images, cameras, vertices, triangles, size, person_masks)
    stylizer = stylizer_from_spec(style, seed) if isinstance(style, str) else style
    timings: dict[str, float] = {}
    t = time.perf_counter()
    layout = choose_layout(vertices, triangles, uv, triangle_uv)
    if face_triangles is None:
        face_triangles = frontal_face_triangles(vertices, triangles)
    surface = texel_surface(vertices, triangles, layout, size, face_triangles)
    timings["uv"] = time.perf_counter() - t
    report(0.1)
    t = time.perf_counter()
    colour, visible, score, clipped, pixel = _project(surface, images, cameras, vertices, triangles, person_masks,
                                                      report)
    timings["project"] = time.perf_counter() - t
    t = time.perf_counter()
    grid = min(LABEL_GRID, size)
    colour_full, visible, gains, delta_e, rejected = _harmonize(surface, surface.to_images(colour), visible, score,
                                                                clipped)
    score = np.where(visible, score, 0.0).astype(np.float32)
    timings["harmonize"] = time.perf_counter() - t
    report(0.6)
    t = time.perf_counter()
    visible_full, score_full = surface.to_images(visible, False), surface.to_images(score)
    best = best_view_labels(score_full, visible_full)
    coarse = graph_cut_labels(*_to_grid(colour_full, visible_full, score_full, grid))
    labels = _upsample_labels(coarse, best, visible_full)
    timings["labeling"] = time.perf_counter() - t
    report(0.75)
    t = time.perf_counter()
    covered, face = surface.mask(), surface.mask(surface.face)
    seen_face = face & (labels >= 0)
    template = np.median(colour_full[labels[seen_face], seen_face], axis=0) if seen_face.any() \
        else np.full(3, 0.75)
    photo = (poisson_fuse(colour_full, labels, covered, template) * 255.0 + 0.5).astype(np.uint8)
    timings["poisson"] = time.perf_counter() - t
    report(0.85)
    t = time.perf_counter()
    guides = texture_guides(surface, vertices, triangles, layout, landmarks) if hasattr(stylizer, "stylize_texture") \
        else None
    texture = _stylize(stylizer, photo, guides)
    timings["stylize"] = time.perf_counter() - t
    report(1.0)
    counts = np.bincount(labels[seen_face], minlength=len(images))
    n_face = max(int(face.sum()), 1)
    return TextureResult(
        texture=texture, labels=labels, best_view_labels=best,
        uv=layout.uv, triangle_uv=layout.triangle_uv, uv_source=layout.source,
        views_used=[int(i) for i in np.flatnonzero(counts >= MIN_VIEW_SHARE * n_face)],
        fill_fraction=float(seen_face.sum() / n_face),
        seam_energy=seam_energy(labels, colour_full), seam_energy_best_view=seam_energy(best, colour_full),
        face_mask=face, style=style if isinstance(style, str) else type(style).__name__, timings=timings,
        photo_texture=photo, covered=covered, gains=gains, overlap_delta_e=delta_e, rejected=rejected,
        source_pixel=_source_pixel(surface, labels, pixel), guides=guides)


def restyle(result: TextureResult, style: str | Stylizer, seed: int = 0) -> np.ndarray:
    """(S, S, 3) uint8: the result's fused photo texture drawn in another style (same guides; the
    result must come from a drawn style, or guides are None and only plain stylize() runs)."""
    stylizer = stylizer_from_spec(style, seed) if isinstance(style, str) else style
    return _stylize(stylizer, result.photo_texture, result.guides)


def _source_pixel(surface: TexelSurface, labels: np.ndarray, pixel: np.ndarray) -> np.ndarray:
    """(S, S, 2) float32: the winning view's pixel per texel, NaN where no view won."""
    lab = labels.reshape(-1)[surface.index].astype(np.int64)
    chosen = pixel[np.maximum(lab, 0), np.arange(len(lab))]
    chosen[lab < 0] = np.nan
    return surface.to_image(chosen.astype(np.float32), fill=np.nan)


def _project(surface, images, cameras, vertices, triangles, person_masks, report):
    """Every view on the texels: colour (v, m, 3), visible (v, m), score (v, m), clipped (v, m), pixel (v, m, 2)."""
    out = []
    for i, (image, camera) in enumerate(zip(images, cameras, strict=True)):
        person = None if person_masks is None else np.asarray(person_masks[i], np.float32)
        out.append(sample_view(surface, image, camera, vertices, triangles, person))
        report(0.1 + 0.4 * (i + 1) / len(images))
    return (np.stack([s.colour for s in out]), np.stack([s.visible for s in out]),
            np.stack([s.score for s in out]), np.stack([s.clipped for s in out]), np.stack([s.pixel for s in out]))


def _harmonize(surface: TexelSurface, colour_full, visible, score, clipped):
    """Views made to agree, then samples the others contradict dropped. On the FIT_GRID grid of
    area-averaged texels (misregistration and skin texture do not count): a coarse gain per view
    first, so that consensus outliers (an occluder in one view) can be found and kept out of the fine
    gain fields, which are then solved and applied. Clipped samples are dropped where another view
    sees the texel. colour_full (v, S, S, 3) the views in UV space, harmonized in place; visible,
    score, clipped (v, m) per texel. Returns (colour_full, visible, gains, (dE before, after), rejected)."""
    usable = visible & ~clipped
    n = colour_full.shape[0]
    g_colour, _, g_usable = _to_grid(colour_full, surface.to_images(usable.astype(np.float32)),
                                     surface.to_images(score), FIT_GRID)
    g_colour, g_usable = g_colour.reshape(n, -1, 3), g_usable.reshape(n, -1)
    g_row, g_col = np.divmod(np.arange(FIT_GRID * FIT_GRID), FIT_GRID)
    g_uv = np.stack([(g_col + 0.5) / FIT_GRID, (g_row + 0.5) / FIT_GRID], axis=1)
    ref = reference_view(visible, score)
    coarse = apply_gains(g_colour, g_uv, solve_gains(g_colour, g_usable, g_uv, ref, grid=2))
    g_outlier = consensus_outliers(coarse, g_usable)
    gains = solve_gains(g_colour, g_usable & ~g_outlier, g_uv, ref)
    g_after = apply_gains(g_colour, g_uv, gains)
    kept = g_usable & ~g_outlier
    delta_e = (overlap_delta_e(g_colour, kept), overlap_delta_e(g_after, kept))
    for view, log_gain in zip(colour_full, gain_images(gains, surface.size), strict=True):
        view *= np.exp(-log_gain)  # zero outside the layout stays zero
        np.clip(view, 0.0, 1.0, out=view)
    drop_clipped = visible & clipped & ((usable.sum(axis=0)[None] - usable) > 0)
    outlier = (g_outlier | consensus_outliers(g_after, g_usable))[:, _grid_cell(surface, FIT_GRID)]
    outlier &= visible & ~drop_clipped
    rejected = {"clipped": int(drop_clipped.sum()), "occluder": int(outlier.sum())}
    return colour_full, visible & ~drop_clipped & ~outlier, gains, delta_e, rejected


def _to_grid(colour: np.ndarray, visible: np.ndarray, score: np.ndarray, grid: int):
    """Views (v, S, S, ...) in UV space on the labeling grid: colour (v, g, g, 3), score, visible (v, g, g)."""
    def down(a):
        return cv2.resize(a, (grid, grid), interpolation=cv2.INTER_AREA)
    g_colour = np.stack([down(c) for c in colour])
    vis = np.stack([down(v.astype(np.float32)) for v in visible])
    g_score = np.stack([down(s) for s in score])
    g_visible = vis >= 0.5
    return g_colour, np.where(g_visible, g_score / np.maximum(vis, 1e-6), 0.0), g_visible


def _grid_cell(surface: TexelSurface, grid: int) -> np.ndarray:
    """(m,) flat index of each texel's cell on the grid x grid labeling grid."""
    row, col = np.divmod(surface.index, surface.size)
    return (row * grid // surface.size) * grid + col * grid // surface.size


def _upsample_labels(coarse: np.ndarray, fine_best: np.ndarray, visible: np.ndarray) -> np.ndarray:
    """Nearest upsampling; texels whose upsampled view does not see them take the best view."""
    size = fine_best.shape[0]
    labels = cv2.resize(coarse, (size, size), interpolation=cv2.INTER_NEAREST).astype(np.int16)
    lab = np.maximum(labels, 0)
    ok = (labels >= 0) & np.take_along_axis(visible, lab[None].astype(np.int64), axis=0)[0]
    return np.where(ok, labels, fine_best).astype(np.int16)


def _stylize(stylizer: Stylizer, photo: np.ndarray, guides: TextureGuides | None) -> np.ndarray:
    """The fused (S, S, 3) uint8 photo texture stylized once, in UV space."""
    if hasattr(stylizer, "stylize_texture") and guides is not None:
        styled = stylizer.stylize_texture(photo, guides)
    else:
        styled = stylizer.stylize(photo)
    if styled.shape != photo.shape or styled.dtype != np.uint8:
        raise InputError(f"stylizer returned {styled.shape} {styled.dtype} for a {photo.shape} uint8 texture")
    return styled
