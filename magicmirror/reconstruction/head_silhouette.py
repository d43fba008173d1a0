"""Fit the generated head's outline to each photo's head-and-hair silhouette (a visual-hull-like
fit): head vertices on a view's rendered outline move along their normals by the signed distance
(distance transform) between the rendered outline and the person mask, and a Laplacian-smoothed
normal offset spreads the moves over the head. The face, the first rings next to it and the neck
cut stay where they are. A view whose mask is unusable (empty, far from the template, or hair cut
off by the frame) is left out; no usable view leaves the template as it was.

Model frame, cm; cameras map model -> image (reconstruction.camera.ViewCamera); masks (H, W) float
person probability (perception.segmentation) in the photo's pixels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture.projection import vertex_normals
from magicmirror.texture.raster import rasterize

FIT_SIZE = 320           # silhouettes are compared at this longest side (pixels)
ITERATIONS = 6
SMOOTHNESS = 250.0       # weight of |L e|^2 against the outline data term
MAX_OFFSET_CM = 2.0
MIN_VIEW_IOU = 0.55      # a mask that overlaps the template's outline less than this is not the head
CONTOUR_COSINE = 0.35    # a vertex is on a view's outline when |n . view| is below this
MAX_TOP_CUT = 0.95       # a view whose mask fills more of the image's top rows than this has lost the head's top
CUT_MARGIN_PX = 6        # nor are those this near the cut (its straight edge is not the head's outline)
BORDER_PX = 3            # a mask this near the image border was cut by the frame there
PAD_PX = 64              # the views are compared this far beyond the photo's frame (fitting scale)
SCALE_STEPS = np.linspace(0.5, 1.3, 17)   # the coarse fit's candidate cranium scales, per axis
SCALE_PRIOR = 0.3        # IoU given up per unit² of scale change: an axis no view sees stays near 1
COARSE_GAIN = 0.1        # the coarse scale is kept when it raises the views' mean IoU by this
RAMP_CM = 3.0            # the coarse scale grows from 0 at the fixed vertices to full over this distance


@dataclass(frozen=True)
class SilhouetteFit:
    """vertices (n, 3) cm the fitted head; views_used: indices of the views fitted to;
    rejected {view index: reason}; iou_before / iou_after: per used view, rendered head vs mask."""

    vertices: np.ndarray
    views_used: list[int]
    rejected: dict[int, str]
    iou_before: list[float]
    iou_after: list[float]


def _scaled(camera: ViewCamera) -> tuple[float, int, int]:
    scale = min(1.0, FIT_SIZE / max(camera.width, camera.height))
    return scale, max(1, round(camera.width * scale)), max(1, round(camera.height * scale))


def render_mask(vertices: np.ndarray, triangles: np.ndarray, camera: ViewCamera) -> np.ndarray:
    """(h', w') bool silhouette of the mesh at the fitting scale."""
    scale, w, h = _scaled(camera)
    pix, z = camera.project(vertices)
    keep = (z[triangles] > 1e-6).all(axis=1)
    return rasterize(pix * scale, triangles[keep], w, h).mask


def head_mask(probability: np.ndarray, camera: ViewCamera, cut_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((h', w') bool the person above the cut, (h', w') bool the region above the cut) at the
    fitting scale; the cut is the image line through the projected cut points (m, 3) (the head's
    vertices at the chin's height: below it clothing often covers the neck)."""
    scale, w, h = _scaled(camera)
    person = cv2.resize(probability.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA) > 0.5
    pix, _ = camera.project(cut_points)
    pix = pix * scale
    slope, intercept = np.polyfit(pix[:, 0], pix[:, 1], 1) if np.ptp(pix[:, 0]) > 1 else (0.0, pix[:, 1].mean())
    xx, yy = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    region = yy < slope * xx + intercept
    return person & region, region


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


def _signed_distance(mask: np.ndarray) -> np.ndarray:
    """(h, w) float px: positive outside the mask, negative inside."""
    m = mask.astype(np.uint8)
    outside = cv2.distanceTransform(1 - m, cv2.DIST_L2, 3)
    inside = cv2.distanceTransform(m, cv2.DIST_L2, 3)
    return outside - inside


def _lookup(image: np.ndarray, pix: np.ndarray) -> np.ndarray:
    x = np.clip(pix[:, 0].astype(int), 0, image.shape[1] - 1)
    y = np.clip(pix[:, 1].astype(int), 0, image.shape[0] - 1)
    return image[y, x]


def _frame_cut(target: np.ndarray) -> np.ndarray:
    """(h, w) bool: near where the mask reaches the image's border (the frame cut the person)."""
    band = np.zeros(target.shape, np.uint8)
    band[:BORDER_PX], band[-BORDER_PX:], band[:, :BORDER_PX], band[:, -BORDER_PX:] = 1, 1, 1, 1
    return cv2.dilate(band & target.astype(np.uint8), np.ones((2 * CUT_MARGIN_PX + 1,) * 2, np.uint8)) > 0


def _offset_votes(vertices, triangles, voters, cameras, targets):
    """Per vertex: the mean wanted normal offset (cm) over the views whose outline it is on, and
    how many views voted.

    The views are compared on canvases padded by PAD_PX beyond the photo, so a template taller
    or wider than the photo's head still meets the mask's outline (unpadded, the part beyond the
    frame had no outline to vote with and stayed up as a spike); only where the person reaches
    the frame's edge is the outline not the head's."""
    normals = vertex_normals(vertices, triangles)
    want, votes = np.zeros(len(vertices)), np.zeros(len(vertices))
    kernel = np.ones((2 * CUT_MARGIN_PX + 1,) * 2, np.uint8)
    for camera, (target, region) in zip(cameras, targets, strict=True):
        scale, w, h = _scaled(camera)
        pix, z = camera.project(vertices)
        pix = pix * scale + PAD_PX
        keep = (z[triangles] > 1e-6).all(axis=1)
        padded_region = np.pad(region, PAD_PX, mode="edge")
        rendered = rasterize(pix, triangles[keep], w + 2 * PAD_PX, h + 2 * PAD_PX).mask & padded_region
        fitted = cv2.erode(padded_region.astype(np.uint8), kernel) > 0
        fitted &= ~np.pad(_frame_cut(target), PAD_PX, mode="edge")
        to_target = _signed_distance(np.pad(target, PAD_PX))
        to_outline = np.abs(_signed_distance(rendered))
        cosine = np.einsum("nd,nd->n", normals, camera.view_direction(vertices))
        on_outline = (voters & _lookup(fitted, pix) & (np.abs(cosine) < CONTOUR_COSINE)
                      & (_lookup(to_outline, pix) < 2.0))
        sideways = np.sqrt(np.maximum(1.0 - cosine ** 2, 0.05))
        cm_per_px = z / (camera.K[0, 0] * scale)
        wanted = -_lookup(to_target, pix) * cm_per_px / sideways
        want[on_outline] += wanted[on_outline]
        votes[on_outline] += 1
    return np.where(votes > 0, want / np.maximum(votes, 1), 0.0), votes, normals


def _smooth_offsets(laplacian: sp.csr_matrix, movable: np.ndarray, want: np.ndarray, votes: np.ndarray) -> np.ndarray:
    """argmin_e sum_votes (e - want)^2 + SMOOTHNESS |L e|^2 over the movable vertices (others 0)."""
    free = np.flatnonzero(movable)
    lap = laplacian[free][:, free]
    system = sp.diags((votes[free] > 0).astype(float)) + SMOOTHNESS * (lap.T @ lap)
    e = np.zeros(len(want))
    # minimum-degree ordering of A^T + A: a third less time than COLAMD on this banded system; the
    # system is symmetric positive definite, so the diagonal pivots need no search (0.12 against
    # 0.19 s a solve on 7,929 unknowns, the same offsets to 1e-11 cm)
    lu = spla.splu(system.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options={"SymmetricMode": True})
    e[free] = lu.solve((votes[free] > 0) * want[free])
    return np.clip(e, -MAX_OFFSET_CM, MAX_OFFSET_CM)


def _fixed_distance(vertices: np.ndarray, triangles: np.ndarray, movable: np.ndarray) -> np.ndarray:
    """(n,) cm along the surface from the nearest fixed vertex (inf with none fixed)."""
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    length = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    n = len(vertices)
    graph = sp.coo_matrix((length, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    fixed = np.flatnonzero(~movable)
    if not len(fixed):
        return np.full(n, np.inf)
    return csgraph.dijkstra(graph, directed=False, indices=fixed, min_only=True)


def _ramp(distance: np.ndarray, length: float) -> np.ndarray:
    """(n,) in [0, 1]: 0 at the fixed vertices, rising smoothly (smoothstep) to 1 at `length` cm."""
    x = np.clip(distance / length, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _ramp_length(scales: np.ndarray, reach_cm: float) -> float:
    """The ramp (cm) over which a move of |scale - 1| x reach_cm starts: at least RAMP_CM and long
    enough that the smoothstep's steepest rise (1.5 / length) times the move stays under 0.8 of the
    surface's own length, so the scaled sheet cannot fold over the rings that stay next to the face."""
    return max(RAMP_CM, 1.5 * float(np.max(np.abs(scales - 1.0))) * reach_cm / 0.8)


def _scaled_cranium(vertices: np.ndarray, ramp: np.ndarray, pivot: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """The vertices with the cranium above pivot's height scaled by scales (3,) about pivot (3,):
    heights above the pivot by scales[1], width and depth by scales[0] and [2] (fading out over
    the 4 cm below the pivot, so the neck keeps its size), each move weighted by ramp (n,)."""
    rel = vertices - pivot
    below = np.clip((rel[:, 1] + 4.0) / 4.0, 0.0, 1.0)
    move = np.stack([(scales[0] - 1.0) * rel[:, 0] * below,
                     (scales[1] - 1.0) * np.maximum(rel[:, 1], 0.0),
                     (scales[2] - 1.0) * rel[:, 2] * below], axis=1)
    return vertices + ramp[:, None] * move


def _triangle_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(f, 3) unnormalised normals (edge cross products) of the (f, 3) triangles."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def _hull_mask(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    hull = cv2.convexHull(np.round(points).astype(np.int32))
    cv2.fillConvexPoly(mask, hull, 1)
    return mask > 0


def coarse_scale(vertices: np.ndarray, triangles: np.ndarray, movable: np.ndarray, voters: np.ndarray,
                 cameras: Sequence[ViewCamera], targets: Sequence[tuple[np.ndarray, np.ndarray]]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """-> (the vertices with the cranium scaled to the views' masks, scales (3,) x, y, z).

    The outline fit moves vertices along their normals and only where they are on an outline, so
    a template much taller or wider than the person's head (a tight hairstyle, a small skull) left
    bumps: neighbours on and off the outline moved by different amounts. First the cranium above
    the voters' lowest height is scaled per axis to the masks: the convex hull of the projected
    voters (the skull above the ears is convex in every view) against the mask above the same
    image row, scales searched one axis at a time (height, width, depth, twice). A scale that turns
    any triangle over is not taken: squashing a tall template onto a short head can fold the sheet
    under the rings that stay next to the face, and the fold shows as a dark patch of back faces
    where the caricature's shape moves the layers apart."""
    distance = _fixed_distance(vertices, triangles, movable)
    moving = np.flatnonzero((distance[triangles] > 0).any(axis=1))
    rest_normals = _triangle_normals(vertices, triangles[moving])
    pivot = np.array([vertices[voters, 0].mean(), vertices[voters, 1].min(), vertices[voters, 2].mean()])
    reach = float(np.abs(vertices[movable] - pivot).max()) if movable.any() else 0.0

    def scaled(scales: np.ndarray, pick=slice(None)) -> np.ndarray:
        ramp = _ramp(distance[pick], _ramp_length(scales, reach))
        return _scaled_cranium(vertices[pick], ramp, pivot, scales)
    padded = []
    for camera, (target, region) in zip(cameras, targets, strict=True):
        scale, w, h = _scaled(camera)
        row = camera.project(pivot)[0][1] * scale + PAD_PX
        # compared above the pivot's row, and not beyond the frame where the frame cut the person
        valid = (np.arange(h + 2 * PAD_PX) < row)[:, None] & ~np.pad(_frame_cut(target), PAD_PX, mode="edge")
        padded.append((camera, scale, np.pad(target & region, PAD_PX) & valid, valid))

    def score(scales: np.ndarray) -> float:
        folded = _triangle_normals(scaled(scales), triangles[moving])
        if np.any(np.einsum("fd,fd->f", folded, rest_normals) <= 0.0):
            return -np.inf
        moved = scaled(scales, voters)
        total = 0.0
        for camera, scale, mask, valid in padded:
            pix = camera.project(moved)[0] * scale + PAD_PX
            total += iou(_hull_mask(pix, mask.shape) & valid, mask)
        return total / len(padded) - SCALE_PRIOR * float(np.sum((scales - 1.0) ** 2))

    best = np.ones(3)
    for axis in (1, 0, 2, 1, 0, 2):
        trials = [np.where(np.arange(3) == axis, s, best) for s in SCALE_STEPS]
        best = trials[int(np.argmax([score(t) for t in trials]))]
    return scaled(best), best


def usable_views(vertices, triangles, cameras, masks) -> tuple[list[int], dict[int, str]]:
    """Views whose head mask can be fitted to, and why the others cannot."""
    used, rejected = [], {}
    for i, (camera, pair) in enumerate(zip(cameras, masks, strict=True)):
        if pair is None or pair[0].sum() < 50:
            rejected[i] = "no person found"
            continue
        mask, region = pair
        if mask[:2].mean() > MAX_TOP_CUT:
            rejected[i] = "hair cut off by the frame"
            continue
        overlap = iou(render_mask(vertices, triangles, camera) & region, mask)
        if overlap < MIN_VIEW_IOU:
            rejected[i] = f"mask overlaps the template head {overlap:.2f} < {MIN_VIEW_IOU}"
            continue
        used.append(i)
    return used, rejected


def fit_head_silhouettes(vertices: np.ndarray, triangles: np.ndarray, movable: np.ndarray,
                         laplacian: sp.csr_matrix, cameras: Sequence[ViewCamera],
                         masks: Sequence[np.ndarray | None], voters: np.ndarray | None = None) -> SilhouetteFit:
    """Fit the movable (n,) bool vertices of a closed head mesh (n, 3) cm to the views' head masks
    ((mask, region) pairs from head_mask, or None where segmentation failed); IoUs are taken
    inside each view's region (above the cut). voters (n,) bool: the movable vertices whose outline
    distances count (default all movable); the others follow through the smoothness term."""
    vertices = np.asarray(vertices, np.float64)
    used, rejected = usable_views(vertices, triangles, cameras, masks)
    cams, targets = [cameras[i] for i in used], [masks[i] for i in used]
    before = [iou(render_mask(vertices, triangles, c) & r, t) for c, (t, r) in zip(cams, targets, strict=True)]
    if not used:
        return SilhouetteFit(vertices, [], rejected, [], [])
    scaled, _ = coarse_scale(vertices, triangles, movable, movable if voters is None else voters & movable,
                             cams, targets)
    scaled_iou = [iou(render_mask(scaled, triangles, c) & r, t) for c, (t, r) in zip(cams, targets, strict=True)]
    # the coarse scale is for templates far from the person; near ones fit better without it
    fitted = scaled if np.mean(scaled_iou) > np.mean(before) + COARSE_GAIN else vertices.copy()
    for _ in range(ITERATIONS):
        want, votes, normals = _offset_votes(fitted, triangles, movable if voters is None else voters & movable,
                                             cams, targets)
        if not votes.any():
            break
        fitted = fitted + _smooth_offsets(laplacian, movable, want, votes)[:, None] * normals
    after = [iou(render_mask(fitted, triangles, c) & r, t) for c, (t, r) in zip(cams, targets, strict=True)]
    return SilhouetteFit(fitted, used, rejected, before, after)
