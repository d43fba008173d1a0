"""The head's own texture (hair, ears, neck, the back of the head) from the photos where they see
it, the rest filled from the hair and skin colours the photos show; every texel is filled.

The head texture is the head sheet's (u, v) square (facemodel.head: u azimuth, v from the face's
outline to the back pole; rows below SHEET_V0 are the cavity colour). Texels map to the surface
through the sheet's grid. A photo's colour is kept only where the head faces the camera, is not
hidden, and looks like hair or skin (the template head is not the person's exact outline, so a
texel may land on background). Unseen texels take the hair colour on the scalp (a template hair
region) and the skin colour elsewhere; near the face's outline the head blends into the face
texture's own outline colours, so the join shows no seam. Images (h, w, 3) uint8 RGB; cm.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from magicmirror.facemodel.head import HEAD_PAD, SHEET_V0, Head
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture.morphology import dilate_binary
from magicmirror.texture.projection import depth_buffer

HEAD_TEXTURE_SIZE = 512
CAVITY_RGB = np.array([44.0, 16.0, 20.0])
MIN_COSINE = 0.25          # a view sees a texel it faces at least this much
DEPTH_TOLERANCE_CM = 0.6
MAX_LAB_DISTANCE = 22.0    # a photo colour this far from both hair and skin is background
HAIR_SKIN_SPREADS = 2.5   # a hair candidate's chroma this close to its photo's face chroma is skin
MIN_HAIR_PIXELS = 200
HAIR_LIT_PERCENTILES = (50, 90)
JOIN_BLEND = 0.06          # share of the sheet (from the face outline) blended into the face's colours


@dataclass(frozen=True)
class HeadTexture:
    """texture (S, S, 3) uint8 RGB, row 0 at v = 1; seen (S, S) bool texels a photo coloured;
    hair_rgb / skin_rgb (3,) the fill colours; hair (S, S) float the hair prior's weight;
    filled_fraction: share of texels given a finite colour before quantization."""

    texture: np.ndarray
    seen: np.ndarray
    hair: np.ndarray
    hair_rgb: np.ndarray
    skin_rgb: np.ndarray
    filled_fraction: float
    seen_rgb: np.ndarray  # (m, 3) float: the photos' colours at the seen texels (before any fill)

    def summary(self) -> dict:
        return {"seen_fraction": round(float(self.seen.mean()), 4), "filled_fraction": round(self.filled_fraction, 5),
                "hair_rgb": [int(c) for c in self.hair_rgb], "skin_rgb": [int(c) for c in self.skin_rgb]}


def texel_points(grid: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points (S, S, 3), outward normals (S, S, 3), sheet fraction t (S, S)) of the head texture's
    texels; rows below SHEET_V0 repeat the outline (they are the cavity colour anyway)."""
    rings, cols = grid.shape[0] - 1, grid.shape[1] - 1
    u = (np.arange(size) + 0.5) / size
    v = 1.0 - (np.arange(size) + 0.5) / size
    t = np.clip((v - SHEET_V0) / (1.0 - SHEET_V0), 0.0, 1.0)
    gr, gc = t * rings, u * cols
    r0 = np.clip(np.floor(gr).astype(int), 0, rings - 1)
    c0 = np.clip(np.floor(gc).astype(int), 0, cols - 1)
    fr, fc = (gr - r0)[:, None, None], (gc - c0)[None, :, None]
    g = grid
    points = ((1 - fr) * ((1 - fc) * g[r0][:, c0] + fc * g[r0][:, c0 + 1])
              + fr * ((1 - fc) * g[r0 + 1][:, c0] + fc * g[r0 + 1][:, c0 + 1]))
    du = np.gradient(points, axis=1)
    dv = np.gradient(points, axis=0)
    normals = np.cross(du, dv)
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-12)
    return points, normals, np.broadcast_to(t[:, None], (size, size))


def _view_colours(image: np.ndarray, camera: ViewCamera, points: np.ndarray, normals: np.ndarray,
                  mesh_v: np.ndarray, mesh_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(colour (S, S, 3) float RGB, weight (S, S)) of one view; weight 0 where unseen."""
    flat = points.reshape(-1, 3)
    pix, z = camera.project(flat)
    zbuf, scale = depth_buffer(mesh_v, mesh_t, camera)
    h, w = image.shape[:2]
    inside = (pix[:, 0] >= 0) & (pix[:, 0] < w - 1) & (pix[:, 1] >= 0) & (pix[:, 1] < h - 1) & (z > 0)
    bx = np.clip((pix[:, 0] * scale).astype(np.int64), 0, zbuf.shape[1] - 1)
    by = np.clip((pix[:, 1] * scale).astype(np.int64), 0, zbuf.shape[0] - 1)
    unoccluded = z <= zbuf[by, bx] + DEPTH_TOLERANCE_CM
    cosine = np.einsum("md,md->m", normals.reshape(-1, 3), camera.view_direction(flat))
    weight = np.where(inside & unoccluded & (cosine > MIN_COSINE), cosine, 0.0) ** 2
    maps = (pix - 0.5).astype(np.float32).reshape(points.shape[:2] + (2,))
    colour = cv2.remap(image, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return colour.astype(np.float64), weight.reshape(points.shape[:2])


def _lab(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(np.clip(rgb, 0, 255).astype(np.float32).reshape(-1, 1, 3) / 255.0,
                        cv2.COLOR_RGB2LAB).reshape(np.shape(rgb))


def hair_prior(points: np.ndarray, head: Head) -> np.ndarray:
    """(S, S) in [0, 1]: where a template hairstyle covers the scalp (above the ears, and behind
    them down to the nape), softened; 0 on the ears, neck and face."""
    shape = head.shape
    ear_top = shape.ear_centre[1] + 0.7 * shape.ear_axes[1]
    nape = shape.ear_centre[1] - 1.1 * shape.ear_axes[1]
    behind = points[..., 2] < shape.ear_centre[2] - 1.2 * shape.ear_axes[2]
    hair = (points[..., 1] > ear_top) | (behind & (points[..., 1] > nape))
    near_ear = (
        np.linalg.norm((np.abs(points) - np.abs(shape.ear_centre)) / (shape.ear_axes * [2.0, 1.2, 1.4]), axis=-1) < 1
    )
    hair &= ~near_ear
    soft = cv2.GaussianBlur(hair.astype(np.float32), (0, 0), points.shape[0] / 120)
    return np.clip(soft, 0.0, 1.0)


def head_texture(images: Sequence[np.ndarray], cameras: Sequence[ViewCamera], head: Head,
                 head_vertices: np.ndarray, outline_rgb: np.ndarray, skin_rgb: np.ndarray,
                 size: int = HEAD_TEXTURE_SIZE, person_masks: Sequence[np.ndarray | None] | None = None,
                 restyle: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> HeadTexture:
    """The head texture from posed photos. head_vertices: the head mesh (the head part) for
    visibility; outline_rgb (N + 1, 3): the face texture's colour along its outline at the sheet's
    azimuths (u = 0..1); skin_rgb (3,): the face's skin colour; person_masks: per view (h, w)
    person probability or None, for the hair colour (photo_hair_colour); restyle: ((S, S, 3) float
    RGB, (3,) hair colour) -> float RGB, the face's style applied to the head before it is blended into the outline
    colours (which are already styled), e.g. head_style.style_like_face."""
    points, normals, t = texel_points(head.grid, size)
    join = np.clip(1.0 - t / JOIN_BLEND, 0.0, 1.0)[..., None]
    u_cols = np.linspace(0, len(outline_rgb) - 1, size)
    outline = np.stack([np.interp(u_cols, np.arange(len(outline_rgb)), outline_rgb[:, c]) for c in range(3)], -1)
    v = 1.0 - (np.arange(size) + 0.5) / size
    cavity = np.broadcast_to((v < SHEET_V0)[:, None], (size, size))
    return texture_at_texels(images, cameras, head, head_vertices, TexelMap(points, normals, t < 0.3, join,
                                                                            outline[None], cavity),
                             skin_rgb, person_masks, restyle)


@dataclass(frozen=True)
class TexelMap:
    """Where a head texture's texels lie: points / normals (S, S, 3) cm on the head; near_face (S, S)
    bool the scalp just past the face's outline (where front photos see the hairline); join (S, S, 1)
    the share of the face's outline colour blended in; outline (S, S, 3) or broadcastable: that
    colour; cavity (S, S) bool texels holding the sockets' dark colour."""

    points: np.ndarray
    normals: np.ndarray
    near_face: np.ndarray
    join: np.ndarray
    outline: np.ndarray
    cavity: np.ndarray


def texture_at_texels(images: Sequence[np.ndarray], cameras: Sequence[ViewCamera], head: Head,
                      head_vertices: np.ndarray, texels: TexelMap, skin_rgb: np.ndarray,
                      person_masks: Sequence[np.ndarray | None] | None = None,
                      restyle: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> HeadTexture:
    """head_texture over any texel layout (a grown sheet's, or a pack's own head uv: uv_texel_map)."""
    points, normals = texels.points, texels.normals
    size = points.shape[0]
    tris = head.part("head").triangles
    colour_sum, weight_sum = np.zeros(points.shape), np.zeros(points.shape[:2])
    views = [_view_colours(im, cam, points, normals, head_vertices, tris) for im, cam in zip(images, cameras,
                                                                                               strict=True)]
    hair_w = hair_prior(points, head)
    hair_rgb = photo_hair_colour(images, cameras, head, person_masks)
    if hair_rgb is None:
        hair_rgb = _hair_colour(views, hair_w, texels.near_face, skin_rgb)
    hair_lab, skin_lab = _lab(hair_rgb), _lab(np.asarray(skin_rgb, np.float64))
    for colour, weight in views:
        lab = _lab(colour)
        plausible = np.minimum(np.linalg.norm(lab - hair_lab, axis=-1), np.linalg.norm(lab - skin_lab, axis=-1))
        weight = np.where(plausible < MAX_LAB_DISTANCE, weight, 0.0)
        colour_sum += weight[..., None] * colour
        weight_sum += weight
    seen = weight_sum > 1e-3
    photo = colour_sum / np.maximum(weight_sum, 1e-9)[..., None]
    prior = hair_w[..., None] * hair_rgb + (1 - hair_w[..., None]) * np.asarray(skin_rgb, np.float64)
    confidence = cv2.GaussianBlur(np.clip(weight_sum * 4, 0, 1).astype(np.float32), (0, 0), size / 100)
    out = confidence[..., None] * np.where(seen[..., None], photo, prior) + (1 - confidence[..., None]) * prior
    if restyle is not None:
        out = restyle(out, hair_rgb)
    out = texels.join * texels.outline + (1 - texels.join) * out
    out[texels.cavity] = CAVITY_RGB
    filled = float(np.isfinite(out).all(axis=-1).mean())
    return HeadTexture(np.clip(np.nan_to_num(out) + 0.5, 0, 255).astype(np.uint8), seen, hair_w, hair_rgb,
                       np.asarray(skin_rgb, np.float64), filled, photo[seen])


def uv_texel_map(vertices: np.ndarray, triangles: np.ndarray, corner_uv: np.ndarray, size: int,
                 outline_points: np.ndarray, outline_rgb: np.ndarray, cavity_uv: np.ndarray,
                 cavity_radius: float, join_cm: float = 1.5, near_face_cm: float = 6.0) -> TexelMap:
    """The texels of a head texture laid out by the mesh's own uv: triangles (f, 3) over vertices
    (n, 3) cm with corner_uv (f, 3, 2) in [0, 1] (v up). A texel no triangle covers takes its nearest
    covered texel's point (so filtering across uv seams finds the right colour); outline_points
    (m, 3) / outline_rgb (m, 3): the face's outline and its texture's colour there, blended in
    within join_cm; cavity_uv (2,) and cavity_radius (texels): the sockets' dark disc."""
    from scipy.ndimage import distance_transform_edt
    from scipy.spatial import cKDTree

    from magicmirror.texture.projection import vertex_normals
    from magicmirror.texture.raster import rasterize

    uv = np.asarray(corner_uv, np.float64).reshape(-1, 2)
    pix = np.stack([uv[:, 0] * size, (1.0 - uv[:, 1]) * size], axis=1)
    raster = rasterize(pix, np.arange(len(pix)).reshape(-1, 3), size, size)
    covered = raster.mask
    _, (iy, ix) = distance_transform_edt(~covered, return_indices=True)
    tri = raster.triangle[iy, ix]
    bary = raster.barycentric[iy, ix].astype(np.float64)
    corners = np.asarray(triangles)[tri]                                  # (S, S, 3)
    points = np.einsum("hwc,hwcd->hwd", bary, np.asarray(vertices, np.float64)[corners])
    vn = vertex_normals(np.asarray(vertices, np.float64), np.asarray(triangles))
    normals = np.einsum("hwc,hwcd->hwd", bary, vn[corners])
    normals /= np.maximum(np.linalg.norm(normals, axis=-1, keepdims=True), 1e-12)
    distance, nearest = cKDTree(outline_points).query(points.reshape(-1, 3))
    distance = distance.reshape(size, size)
    join = np.clip(1.0 - distance / join_cm, 0.0, 1.0)[..., None]
    yy, xx = np.mgrid[0:size, 0:size] + 0.5
    cavity = np.hypot(xx - cavity_uv[0] * size, yy - (1.0 - cavity_uv[1]) * size) <= cavity_radius
    return TexelMap(points, normals, distance < near_face_cm, join,
                    np.asarray(outline_rgb, np.float64)[nearest].reshape(size, size, 3), cavity)


def free_texel_spot(corner_uv: np.ndarray, size: int) -> tuple[np.ndarray, float]:
    """((2,) uv, radius in texels) of the largest disc of a size² texture that no triangle of
    corner_uv (f, 3, 2) covers: where a layout without one gets its cavity colour."""
    from scipy.ndimage import distance_transform_edt

    from magicmirror.texture.raster import rasterize

    uv = np.asarray(corner_uv, np.float64).reshape(-1, 2)
    pix = np.stack([uv[:, 0] * size, (1.0 - uv[:, 1]) * size], axis=1)
    covered = rasterize(pix, np.arange(len(pix)).reshape(-1, 3), size, size).mask
    free = distance_transform_edt(~np.pad(covered, 1, constant_values=True))[1:-1, 1:-1]
    y, x = np.unravel_index(int(np.argmax(free)), free.shape)
    return np.array([(x + 0.5) / size, 1.0 - (y + 0.5) / size]), float(free[y, x])


def template_head_texture(head: Head, hair_rgb, skin_rgb, size: int = HEAD_TEXTURE_SIZE) -> np.ndarray:
    """(S, S, 3) uint8: the head texture with no photos: the template hair region in hair_rgb, the
    rest in skin_rgb, the cavity rows dark (e.g. for generated identities)."""
    points, _, _ = texel_points(head.grid, size)
    w = hair_prior(points, head)[..., None]
    out = w * np.asarray(hair_rgb, np.float64) + (1 - w) * np.asarray(skin_rgb, np.float64)
    v = 1.0 - (np.arange(size) + 0.5) / size
    out[v < SHEET_V0] = CAVITY_RGB
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def _dilate_near(mask: np.ndarray, kernel: np.ndarray, radius: int) -> np.ndarray:
    """cv2.dilate of a (h, w) uint8 0/1 mask by a kernel of that radius (morphology.dilate_binary),
    computed only on the mask's bounding box grown by the radius: farther pixels stay 0."""
    ys, xs = np.nonzero(mask)
    out = np.zeros_like(mask)
    if not len(ys):
        return out
    y0, y1 = max(ys.min() - radius, 0), min(ys.max() + radius + 1, mask.shape[0])
    x0, x1 = max(xs.min() - radius, 0), min(xs.max() + radius + 1, mask.shape[1])
    out[y0:y1, x0:x1] = dilate_binary(mask[y0:y1, x0:x1], kernel)
    return out


def _hair_pixels(image: np.ndarray, camera: ViewCamera, head: Head, person: np.ndarray) -> np.ndarray:
    """(m, 3) float RGB of one photo's hair candidates: the person, inside the projected upper head
    (above the ears' lower half: the scalp, the temples and the hair beside them), outside the face's
    outline grown by a tenth of its size, and not coloured like this photo's own face skin (its
    forehead above the outline, the ears): a skin pixel's chroma (a*, b*) lies within HAIR_SKIN_SPREADS
    robust deviations (1.4826 MAD) of the face's; blond hair is as light as skin but less red."""
    h, w = image.shape[:2]
    shape = head.shape
    upper = head.part("head").vertices
    upper = upper[upper[:, 1] > shape.ear_centre[1] - 0.5 * shape.ear_axes[1]]
    hull_pix, _ = camera.project(upper)
    face_pix, _ = camera.project(head.outline_points())
    region = np.zeros((h, w), np.uint8)
    cv2.fillConvexPoly(region, cv2.convexHull(np.round(hull_pix).astype(np.int32)), 1)
    face = np.zeros((h, w), np.uint8)
    cv2.fillPoly(face, [np.round(face_pix).astype(np.int32)], 1)
    if not face.any():
        return np.zeros((0, 3))
    skin_ab = _lab(image[face > 0].astype(np.float64))[:, 1:]
    skin_mid = np.median(skin_ab, axis=0)
    skin_spread = np.maximum(1.4826 * np.median(np.abs(skin_ab - skin_mid), axis=0), 1.0)
    grow = max(1, int(0.1 * np.ptp(face_pix[:, 0])))
    face = _dilate_near(face, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow + 1, 2 * grow + 1)), grow)
    pixels = image[(region > 0) & (face == 0) & (np.asarray(person) > 0.5)].astype(np.float64)
    if not len(pixels):
        return pixels
    skin_score = np.linalg.norm((_lab(pixels)[:, 1:] - skin_mid) / skin_spread, axis=-1)
    return pixels[skin_score > HAIR_SKIN_SPREADS]


def photo_hair_colour(images, cameras, head: Head, person_masks) -> np.ndarray | None:
    """(3,) RGB hair colour from the photos' person masks: every masked view's _hair_pixels pooled,
    the per-channel median of their lit half without highlights (lightness between the
    HAIR_LIT_PERCENTILES): the base colour a painter would choose, as shadowed strands and dark
    views would pull a plain median of blond hair to a brown nobody has;
    None when no masks are given or under MIN_HAIR_PIXELS are found."""
    if person_masks is None:
        return None
    samples = [_hair_pixels(im, cam, head, m) for im, cam, m in zip(images, cameras, person_masks, strict=True)
               if m is not None]
    pixels = np.concatenate(samples) if samples else np.zeros((0, 3))
    if len(pixels) < MIN_HAIR_PIXELS:
        return None
    lightness = _lab(pixels)[:, 0]
    lo, hi = np.percentile(lightness, HAIR_LIT_PERCENTILES)
    return np.median(pixels[(lightness >= lo) & (lightness <= hi)], axis=0)


def _hair_colour(views, hair_w: np.ndarray, near_face: np.ndarray, skin_rgb: np.ndarray) -> np.ndarray:
    """The hair colour: the median of well-seen photo colours on the front of the scalp (just past
    the face's outline, where the front photos see hair); a dark brown when no view sees it."""
    samples = []
    for colour, weight in views:
        pick = (weight > 0.3) & (hair_w > 0.9) & near_face
        samples.append(colour[pick])
    samples = np.concatenate(samples) if samples else np.zeros((0, 3))
    if len(samples) < 20:
        return np.array([70.0, 52.0, 40.0])
    return np.median(samples, axis=0)


def pad_head_texture(texture: np.ndarray, side: int) -> np.ndarray:
    """(side, side, 3): the head texture shrunk by HEAD_PAD on each edge and bordered by its own
    wrapped (u: the azimuth is periodic) and replicated (v) texels, as atlas_uv addresses it."""
    pad = max(1, round(HEAD_PAD * side))
    inner = cv2.resize(texture, (side - 2 * pad, side - 2 * pad), interpolation=cv2.INTER_AREA)
    wrapped = cv2.copyMakeBorder(inner, 0, 0, pad, pad, cv2.BORDER_WRAP)
    return cv2.copyMakeBorder(wrapped, pad, pad, 0, 0, cv2.BORDER_REPLICATE)
