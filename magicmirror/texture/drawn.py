"""The drawing operations the built-in styles are made of, on float images in [0, 1] or Lab.

- flatten_lighting: the photo's low-frequency light removed (a drawing's tones come from the
  drawn shading, not from the lamp that lit the photo);
- skin_weight / remove_skin_shading: the photo's shading on the skin taken off (its albedo kept),
  so a palette gives the skin one base tone and the cel shading alone draws the shape;
- compress_shadows: the skin's dark shading made shallow (no bruise-like patches);
- palette: k-means colours of the skin, hair and lips, each texel snapped to its nearest (cel
  painting's flat areas), with soft edges;
- cel_shading: bands of a fixed key light on the surface normals;
- xdog: difference-of-Gaussians edges with a soft threshold (Winnemöller's XDoG), the image lines;
- halftone, hatching, paper, pigment edges: the finishes of comic, pencil and watercolour.
Lengths are in pixels at 1024 and scale with the image (the `scale` argument).
"""

from __future__ import annotations

import cv2
import numpy as np

KEY_LIGHT = np.array([-0.35, 0.45, 0.82])  # model frame: from the subject's right, above, in front
# Lab weights of the palette's distances: chroma over lightness, so the areas follow what things are
# (skin, hair, lips) rather than how the photo's light fell on them (the cel shading redraws that).
REGION_WEIGHT = np.array([0.3, 2.0, 2.0], np.float32)
SHADOW_SQUASH = 0.75   # compress_shadows removes this share of a shadow's depth beyond its limit
SKIN_SPREADS = 3.0     # a chroma within this many robust deviations of the face's median is skin (fading over 1 more)
SKIN_SHADING_SIGMA = 12.0  # px at 1024: the skin's illumination is its lightness averaged over this (skin texels only)
MERGE_DISTANCE = 16.0  # palette entries closer than this (REGION_WEIGHT-scaled, 8-bit Lab) are one colour


def masked_blur(image: np.ndarray, mask: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur of image (h, w[, c]) float32 using only the mask's (h, w) texels (normalised)."""
    m = mask.astype(np.float32)
    num = cv2.GaussianBlur(image * (m[..., None] if image.ndim == 3 else m), (0, 0), sigma)
    den = cv2.GaussianBlur(m, (0, 0), sigma)
    den = np.maximum(den, 1e-4)
    return num / (den[..., None] if image.ndim == 3 else den)


def abstract(rgb: np.ndarray, passes: int, scale: float) -> np.ndarray:
    """(h, w, 3) uint8 -> uint8: bilateral passes that flatten skin texture and keep edges."""
    out = rgb
    d = max(5, int(round(9 * scale)) | 1)
    for _ in range(passes):
        out = cv2.bilateralFilter(out, d, 30.0, 4.0 * scale)
    return out


def flatten_lighting(lab: np.ndarray, mask: np.ndarray, amount: float, scale: float) -> np.ndarray:
    """Lab with `amount` of the lightness's low-frequency variation (sigma 60 px) over the mask removed."""
    if amount <= 0:
        return lab
    L = lab[..., 0]
    h, w = L.shape
    small = (max(8, w // 8), max(8, h // 8))  # a 60-px blur loses nothing at 1/8 resolution (time)
    low = masked_blur(cv2.resize(L, small, interpolation=cv2.INTER_AREA),
                      cv2.resize(mask.astype(np.float32), small, interpolation=cv2.INTER_AREA) > 0.5,
                      60.0 * scale * small[0] / w)
    low = cv2.resize(low, (w, h), interpolation=cv2.INTER_LINEAR)
    level = float(np.median(L[mask])) if mask.any() else float(L.mean())
    out = lab.copy()
    out[..., 0] = L - amount * (low - level)
    return out


def skin_weight(lab: np.ndarray, mask: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """(h, w) float32 in [0, 1]: 1 where a texel's chroma (a*, b*) lies within SKIN_SPREADS robust
    deviations (1.4826 MAD, at least 2 per channel) of the mask's median, 0 beyond one more; 0 where
    keep (h, w) in [0, 1] (the brows) is 1. Lips, irises, sclera, hair of another hue are not skin;
    a shadow on the skin keeps the skin's hue, so it is."""
    sel = (lab[mask] if mask.any() else lab.reshape(-1, 3))[::7, 1:]  # every 7th: the same medians, faster
    mid = np.median(sel, axis=0)
    spread = np.maximum(1.4826 * np.median(np.abs(sel - mid), axis=0), 2.0).astype(np.float32)
    d = np.sqrt((((lab[..., 1:] - mid.astype(np.float32)) / spread) ** 2).sum(-1))
    w = np.clip(SKIN_SPREADS + 1.0 - d, 0.0, 1.0)
    if keep is not None:
        w = w * (1.0 - np.clip(keep, 0.0, 1.0))
    return w.astype(np.float32)


def remove_skin_shading(lab: np.ndarray, mask: np.ndarray, covered: np.ndarray, amount: float, scale: float,
                        keep: np.ndarray | None = None) -> np.ndarray:
    """Lab with `amount` of the photo's shading on the skin of the covered (h, w) texels removed
    (Retinex-style, subtractive in 8-bit Lab; skin told by the mask's (h, w) colours): the
    illumination is the skin texels' own average (skin_weight, SKIN_SHADING_SIGMA, other texels left
    out so lips and brows do not darken it), its offset from the median skin colour taken off each
    skin texel in all three channels (a shadow is darker and redder).
    What remains is the skin's albedo: one tone for a palette, the shape left to the cel shading."""
    if amount <= 0:
        return lab
    h, w = lab.shape[:2]
    weight = skin_weight(lab, mask, keep) * covered
    if not weight.any():
        return lab
    f = 4  # a 12-px average loses nothing at 1/4 resolution (time)
    small = (max(8, w // f), max(8, h // f))
    lab_s = cv2.resize(lab, small, interpolation=cv2.INTER_AREA)
    w_s = cv2.resize(weight, small, interpolation=cv2.INTER_AREA)
    sigma = SKIN_SHADING_SIGMA * scale * small[0] / w
    num = cv2.GaussianBlur(lab_s * w_s[..., None], (0, 0), sigma)
    den = cv2.GaussianBlur(w_s, (0, 0), sigma)
    skin = w_s > 0.5
    level = np.median(lab_s[skin], axis=0) if skin.any() else np.median(lab_s.reshape(-1, 3), axis=0)
    offset = np.where(den[..., None] > 1e-3, num / np.maximum(den, 1e-3)[..., None] - level, 0.0)
    offset = cv2.resize(offset.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    return (lab - (amount * weight)[..., None] * offset).astype(np.float32)


def auto_tone(lab: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Lightness 2nd-98th percentile over the mask to [30, 245] (OpenCV 8-bit Lab scale); the median
    chroma of the mask's brighter half moved to a warm skin tone (no grey or green casts)."""
    sel = lab[mask] if mask.any() else lab.reshape(-1, 3)
    lo, hi = np.percentile(sel[:, 0], [2, 98])
    out = lab.copy()
    out[..., 0] = (lab[..., 0] - lo) * (215.0 / max(hi - lo, 1.0)) + 30.0
    bright = sel[sel[:, 0] >= np.median(sel[:, 0])]
    out[..., 1:] -= np.median(bright[:, 1:], axis=0) - np.array([140.0, 146.0], np.float32)
    return out


def compress_shadows(lab: np.ndarray, mask: np.ndarray, depth: float, keep: np.ndarray | None = None,
                     chroma_radius: float = 40.0) -> np.ndarray:
    """Lab with the skin's shadows and shine made shallow: how far a texel is darker (or lighter)
    than the mask's median lightness is kept up to `depth` (8-bit L; lips and soft shading keep
    theirs) and a quarter of it beyond (deep photo shadows become light ones), in full where its chroma
    is the mask's median chroma and fading out at chroma_radius (lips, irises, dark hair keep theirs)
    and where keep (h, w) in [0, 1] (the brows) is 1.
    A photo's shadows under the eyes and cheekbones, snapped to a palette, read as bruises."""
    sel = lab[mask] if mask.any() else lab.reshape(-1, 3)
    mid = np.median(sel[::7], axis=0)  # every 7th texel: the same median, a seventh of the time
    skin_like = np.clip(1.0 - np.linalg.norm(lab[..., 1:] - mid[1:], axis=-1) / chroma_radius, 0.0, 1.0)
    if keep is not None:
        skin_like = skin_like * (1.0 - np.clip(keep, 0.0, 1.0))
    offset = lab[..., 0] - mid[0]  # highlights too: a photo's shine snapped to a palette is a pale blotch
    excess = np.sign(offset) * np.maximum(np.abs(offset) - depth, 0.0)
    out = lab.copy()
    out[..., 0] -= skin_like * SHADOW_SQUASH * excess
    return out


def palette(lab: np.ndarray, mask: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    """(k, 3) Lab palette: k-means of the mask's texels (a fixed subsample and seed: deterministic)."""
    sel = lab[mask] if mask.any() else lab.reshape(-1, 3)
    rng = np.random.default_rng(seed)
    sample = sel[rng.choice(len(sel), size=min(len(sel), 20000), replace=False)].astype(np.float32)
    cv2.setRNGSeed(seed)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 0.5)
    _, labels, centres = cv2.kmeans(sample * REGION_WEIGHT, k, None, criteria, 2, cv2.KMEANS_PP_CENTERS)
    return _merge_close(centres / REGION_WEIGHT, np.bincount(labels.ravel(), minlength=k).astype(np.float64))


def _merge_close(centres: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Palette entries closer than MERGE_DISTANCE (REGION_WEIGHT-scaled Lab) merged into their
    count-weighted mean: k-means splits the skin into tones along the photo's shading, and one skin
    tone under the cel shading is what a painter would use."""
    centres, counts = [c for c in centres.astype(np.float64)], list(counts)
    while len(centres) > 1:
        pts = np.asarray(centres) * REGION_WEIGHT
        d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts)) * 1e9
        a, b = np.unravel_index(np.argmin(d), d.shape)
        if d[a, b] >= MERGE_DISTANCE:
            break
        total = counts[a] + counts[b]
        merged = (centres[a] * counts[a] + centres[b] * counts[b]) / max(total, 1.0)
        for i in sorted((a, b), reverse=True):
            del centres[i], counts[i]
        centres.append(merged)
        counts.append(total)
    return np.asarray(centres, np.float32)


def snap_to_palette(lab: np.ndarray, colours: np.ndarray, softness: float, scale: float,
                    regions_px: int = 256) -> np.ndarray:
    """Each pixel's colour moved to its palette entry: regions are chosen on a smoothed copy at
    regions_px resolution (chroma weighted 1.5x) and median-filtered, so the flat areas have the
    clean outlines of a painting rather than the speckle of a posterized photo (REGION_WEIGHT); the result is
    blended with the continuous colour by softness and anti-aliased."""
    h, w = lab.shape[:2]
    small = cv2.resize(lab, (regions_px, regions_px), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), 1.2)
    d = (((small[..., None, :] - colours[None, None]) * REGION_WEIGHT) ** 2).sum(-1)
    region = cv2.medianBlur(np.argmin(d, axis=-1).astype(np.uint8), 9)
    region = cv2.resize(region, (w, h), interpolation=cv2.INTER_NEAREST)
    flat = cv2.GaussianBlur(colours[region].astype(np.float32), (0, 0), 1.5 * scale)
    return (1.0 - softness) * flat + softness * lab


def cel_shading(normals: np.ndarray, bands: int, softness: float) -> np.ndarray:
    """(h, w) float32 in [0, 1]: the key light on the (h, w, 3) normals, in `bands` steps (0: smooth)."""
    lam = np.clip(normals @ KEY_LIGHT / np.linalg.norm(KEY_LIGHT), 0.0, 1.0)
    if bands <= 0:
        return lam.astype(np.float32)
    x = lam * bands
    step = np.floor(x)
    frac = x - step
    edge = np.clip((frac - 0.5) / max(softness, 1e-3) + 0.5, 0.0, 1.0)
    return np.clip((step + edge) / bands, 0.0, 1.0).astype(np.float32)


def xdog(grey: np.ndarray, scale: float, sigma: float = 1.6, k: float = 1.6, threshold: float = 0.02,
         softness: float = 0.03) -> np.ndarray:
    """(h, w) float32 ink in [0, 1] where grey (h, w, float in [0, 1]) is darker than its surround."""
    s = sigma * scale
    dog = cv2.GaussianBlur(grey, (0, 0), s) - cv2.GaussianBlur(grey, (0, 0), k * s)
    return np.clip((-dog - threshold) / softness, 0.0, 1.0).astype(np.float32)


def halftone(tone: np.ndarray, scale: float, period: float = 11.0) -> np.ndarray:
    """(h, w) float32 ink in [0, 1]: round dots on a 45-degree grid, larger where tone (0 light, 1 dark) is."""
    h, w = tone.shape
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    p = period * scale
    u, v = (x + y) / (p * np.sqrt(2)), (x - y) / (p * np.sqrt(2))
    dist = np.hypot(u - np.round(u), v - np.round(v))  # 0 at a dot's centre, ~0.7 at most
    radius = 0.55 * np.sqrt(np.clip(tone, 0.0, 1.0))
    return np.clip((radius - dist) * (p * 1.2) + 0.5, 0.0, 1.0).astype(np.float32)


def hatching(tone: np.ndarray, scale: float, seed: int) -> np.ndarray:
    """(h, w) float32 graphite in [0, 1]: diagonal strokes where tone > 0.25, crossed where > 0.55."""
    rng = np.random.default_rng(seed)
    h, w = tone.shape
    out = np.zeros((h, w), np.float32)
    length = max(5, int(round(15 * scale)))
    for angle, start in ((45.0, 0.25), (-45.0, 0.55)):
        noise = rng.random((h, w), dtype=np.float32)
        kernel = np.zeros((length, length), np.float32)
        kernel[length // 2, :] = 1.0 / length
        rot = cv2.getRotationMatrix2D((length / 2 - 0.5, length / 2 - 0.5), angle, 1.0)
        kernel = cv2.warpAffine(kernel, rot, (length, length))
        strokes = cv2.filter2D(noise, -1, kernel / max(kernel.sum(), 1e-6))
        strokes = (strokes - strokes.mean()) / max(float(strokes.std()), 1e-6)
        amount = np.clip((tone - start) / (1.0 - start), 0.0, 1.0)
        out = np.maximum(out, np.clip(strokes * 0.6 + amount * 2.2 - 1.6, 0.0, 1.0) * (amount > 0))
    return out


def paper(shape: tuple[int, int], scale: float, seed: int) -> np.ndarray:
    """(h, w) float32 around 1: a paper grain (two octaves of smoothed noise), +-4 %."""
    rng = np.random.default_rng(seed + 7)
    grain = np.zeros(shape, np.float32)
    for sigma, amp in ((1.0, 0.5), (5.0, 1.0)):
        n = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), sigma * scale)
        grain += amp * n / max(float(n.std()), 1e-6)
    return 1.0 + 0.027 * grain


def pigment_edges(rgb: np.ndarray, scale: float) -> np.ndarray:
    """(h, w) float32 in [0, 1]: where a watercolour wash pools, the borders of its colour areas."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    blur = cv2.GaussianBlur(grey, (0, 0), 2.0 * scale)
    gx, gy = cv2.Sobel(blur, cv2.CV_32F, 1, 0), cv2.Sobel(blur, cv2.CV_32F, 0, 1)
    mag = np.hypot(gx, gy)
    return np.clip(mag / (0.08 + float(np.percentile(mag, 99)) * 0.5), 0.0, 1.0)
