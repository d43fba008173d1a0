"""Caricature stylization of the fused texture, once, after fusion (paper Sec. 4.2, in place of
CariStyGAN): the views' labels can never show as patches of different style.

No pretrained CariStyGAN can be had here, so two backends share one interface,
`Stylizer.stylize(rgb) -> rgb` on (h, w, 3) uint8 RGB images of any size:
- BuiltinStylizer: drawn styles (drawn.py's operations): the photo's lighting flattened, colours
  snapped to a k-means palette, cel shading of a fixed key light on the surface normals, ink from
  the landmark contours, the mesh creases and XDoG image edges, and a medium's finish (halftone,
  wash and paper, hatching); `stylize_texture(rgb, guides)` takes lineart.TextureGuides, and the
  reference style adds colour-statistics transfer (Reinhard et al., in Lab) towards an image.
- OnnxStylizer: any image-to-image ONNX model (onnxruntime); input and output shapes are checked
  when it is loaded (style_spec.py loads the file).
Lengths in pixels are given for a 1024-pixel image and scale with the image's longest side.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.texture import drawn


class Stylizer(Protocol):
    def stylize(self, rgb: np.ndarray) -> np.ndarray:
        """(h, w, 3) uint8 RGB -> (h, w, 3) uint8 RGB of the same size."""


class IdentityStylizer:
    """`--style none`: the photo texture."""

    def stylize(self, rgb: np.ndarray) -> np.ndarray:
        return rgb


@dataclass(frozen=True)
class StyleParams:
    """One drawn style. medium: the finish, "cel" | "comic" | "ink" | "watercolor" | "sketch";
    smooth_passes: bilateral passes before anything (skin texture off); flatten in [0, 1]: share
    of the photo's low-frequency lighting removed; colours: palette size (0 = continuous colour);
    softness in [0, 1]: how much of the continuous colour shows through the palette; bands: cel bands
    of the key light (0 = smooth) and shade: its strength; saturation: chroma gain; lines_image /
    lines_contour / lines_crease: ink of the XDoG image edges, the landmark contours and the mesh
    creases; brow: darkening of the brows; shadow_depth: the deepest the skin's own shading may go
    below its median lightness (8-bit L; 0 = as photographed), so dark tones are left to the lines; ink (3,)
    uint8 RGB line colour; transfer: blend in [0, 1]
    towards the reference's Lab statistics (ref_mean, ref_std (3,), OpenCV 8-bit Lab)."""

    medium: str = "cel"
    smooth_passes: int = 2
    flatten: float = 0.7
    colours: int = 6
    softness: float = 0.25
    bands: int = 3
    shade: float = 0.3
    saturation: float = 1.15
    lines_image: float = 0.8
    lines_contour: float = 0.9
    lines_crease: float = 0.5
    brow: float = 0.5
    ink: tuple[int, int, int] = (40, 26, 22)
    shadow_depth: float = 0.0
    transfer: float = 0.0
    ref_mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ref_std: tuple[float, float, float] = (1.0, 1.0, 1.0)


NAMED_STYLES: dict[str, StyleParams] = {
    "comic": StyleParams(medium="comic", flatten=0.8, colours=5, softness=0.1, bands=2, shade=0.4,
                         saturation=1.3, lines_image=0.7, lines_contour=1.0, lines_crease=0.8, brow=0.6,
                         ink=(22, 16, 16)),
    "cel": StyleParams(medium="cel", flatten=0.8, colours=5, softness=0.1, bands=3, shade=0.18, saturation=1.2,
                       lines_image=0.4, lines_contour=0.85, lines_crease=0.5, ink=(80, 40, 32), shadow_depth=22.0),
    "watercolor": StyleParams(medium="watercolor", smooth_passes=3, flatten=0.6, colours=6, softness=0.3,
                              bands=0, shade=0.3, saturation=1.15, lines_image=0.3, lines_contour=0.5,
                              lines_crease=0.3, brow=0.35, ink=(96, 58, 50)),
    "sketch": StyleParams(medium="sketch", smooth_passes=1, flatten=0.6, colours=0, bands=0, shade=0.6,
                          saturation=0.6, lines_image=0.75, lines_contour=0.9, lines_crease=0.7, brow=0.5,
                          ink=(52, 50, 56)),
    "ink": StyleParams(medium="ink", flatten=0.8, colours=4, softness=0.0, bands=2, shade=0.45, saturation=0.9,
                       lines_image=0.8, lines_contour=1.0, lines_crease=0.9, brow=0.8, ink=(58, 30, 20)),
    "pop": StyleParams(medium="comic", flatten=0.9, colours=4, softness=0.0, bands=2, shade=0.5, saturation=1.9,
                       lines_image=0.8, lines_contour=1.0, lines_crease=0.8, brow=0.7, ink=(10, 10, 30)),
    "pastel": StyleParams(medium="watercolor", smooth_passes=3, flatten=0.8, colours=5, softness=0.2, bands=3,
                          shade=0.2, saturation=0.8, lines_image=0.25, lines_contour=0.45, lines_crease=0.2,
                          brow=0.3, ink=(120, 96, 110), transfer=0.5, ref_mean=(190.0, 140.0, 140.0),
                          ref_std=(25.0, 6.0, 8.0)),
}
MEDIA = ("cel", "comic", "ink", "watercolor", "sketch")


@dataclass(frozen=True)
class _Plain:
    """Guides for an image that is not a texture: every pixel counts, no normals or contours."""

    covered: np.ndarray
    face: np.ndarray
    normals: np.ndarray | None = None
    strokes: np.ndarray | None = None
    brows: np.ndarray | None = None
    creases: np.ndarray | None = None


def lab_statistics(rgb: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per-channel mean and std of an (h, w, 3) uint8 RGB image in OpenCV's 8-bit Lab."""
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float64)
    return tuple(lab.mean(axis=0)), tuple(np.maximum(lab.std(axis=0), 1.0))


def reference_params(reference: np.ndarray, base: StyleParams = NAMED_STYLES["cel"]) -> StyleParams:
    """The base style with full colour-statistics transfer from a (h, w, 3) uint8 RGB reference."""
    mean, std = lab_statistics(reference)
    return replace(base, transfer=1.0, ref_mean=mean, ref_std=std)


def random_params(seed: int) -> StyleParams:
    """A seeded random drawn style: a medium, its palette, shading and line weights, and a colour mood
    pulled part-way towards a random (but skin-plausible) target."""
    rng = np.random.default_rng(seed)
    base = NAMED_STYLES[("comic", "cel", "watercolor", "sketch", "ink")[int(rng.integers(5))]]
    return replace(
        base, colours=base.colours and int(rng.integers(4, 9)), bands=base.bands and int(rng.integers(2, 5)),
        shade=float(rng.uniform(0.2, 0.5)), saturation=float(base.saturation * rng.uniform(0.8, 1.3)),
        lines_image=float(base.lines_image * rng.uniform(0.6, 1.1)),
        lines_crease=float(base.lines_crease * rng.uniform(0.5, 1.2)), transfer=float(rng.uniform(0.2, 0.5)),
        ref_mean=(float(rng.uniform(150, 200)), float(rng.uniform(132, 150)), float(rng.uniform(130, 160))),
        ref_std=(float(rng.uniform(25, 45)), float(rng.uniform(4, 10)), float(rng.uniform(5, 12))),
    )


class BuiltinStylizer:
    """The built-in drawn looks; deterministic for given params (and seed, for paper and strokes).

    stylize_texture(texture, guides) works in UV space with the TextureGuides of lineart.py (normals
    for the cel shading, landmark contours, creases); stylize(rgb) draws any image with image edges
    and luminance shading only."""

    def __init__(self, params: StyleParams, seed: int = 0):
        if params.medium not in MEDIA:
            raise InputError(f"style medium {params.medium!r}: use one of {', '.join(MEDIA)}")
        self.params = params
        self.seed = seed

    def stylize(self, rgb: np.ndarray) -> np.ndarray:
        everything = np.ones(rgb.shape[:2], bool)
        return self.stylize_texture(rgb, _Plain(everything, everything))

    def stylize_texture(self, rgb: np.ndarray, guides) -> np.ndarray:
        p = self.params
        scale = max(rgb.shape[:2]) / 1024.0
        mask = guides.face if guides.face.any() else guides.covered
        smooth = drawn.abstract(rgb, p.smooth_passes, scale)
        lab = cv2.cvtColor(smooth.astype(np.float32) / 255.0, cv2.COLOR_RGB2LAB)
        lab = _to_8bit_lab(lab)
        lab = drawn.flatten_lighting(lab, guides.covered, p.flatten, scale)
        lab = drawn.auto_tone(lab, mask)
        if p.transfer > 0:
            lab = _transfer(lab, p, mask)
        lab[..., 1:] = 128.0 + (lab[..., 1:] - 128.0) * p.saturation
        if p.colours:
            # a palette of the photo's shaded skin paints its shadows as islands: quantize the albedo
            lab = drawn.remove_skin_shading(lab, mask, guides.covered, 1.0, scale, guides.brows)
        if p.shadow_depth > 0:
            lab = drawn.compress_shadows(lab, mask, p.shadow_depth, guides.brows)
        if p.colours:
            lab = drawn.snap_to_palette(lab, drawn.palette(lab, mask, p.colours, self.seed), p.softness, scale)
        tone = _shading(guides, lab, p)
        lab[..., 0] *= 1.0 - p.shade * (1.0 - tone)
        if guides.brows is not None:
            lab[..., 0] *= 1.0 - 0.45 * p.brow * guides.brows
        base = cv2.cvtColor(_from_8bit_lab(lab), cv2.COLOR_LAB2RGB)
        grey = cv2.cvtColor(smooth, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
        lines = _lines(guides, grey, p, scale)
        out = _MEDIA[p.medium](base, lines, 1.0 - tone, p, scale, self.seed)
        return (np.clip(out, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _to_8bit_lab(lab: np.ndarray) -> np.ndarray:
    """Float Lab (L 0..100, a, b about -128..127) -> OpenCV's 8-bit scale, as float32."""
    return np.stack([lab[..., 0] * 2.55, lab[..., 1] + 128.0, lab[..., 2] + 128.0], axis=-1).astype(np.float32)


def _from_8bit_lab(lab: np.ndarray) -> np.ndarray:
    out = np.stack([lab[..., 0] / 2.55, lab[..., 1] - 128.0, lab[..., 2] - 128.0], axis=-1)
    out[..., 0] = np.clip(out[..., 0], 0.0, 100.0)
    return out.astype(np.float32)


def _transfer(lab: np.ndarray, p: StyleParams, mask: np.ndarray) -> np.ndarray:
    """Reinhard colour transfer: match the mask's per-channel Lab mean and std to the reference, blended."""
    sel = lab[mask]
    mean, std = sel.mean(axis=0), np.maximum(sel.std(axis=0), 1.0)
    moved = (lab - mean) * (np.asarray(p.ref_std) / std) + np.asarray(p.ref_mean)
    return ((1.0 - p.transfer) * lab + p.transfer * moved).astype(np.float32)


def _shading(guides, lab: np.ndarray, p: StyleParams) -> np.ndarray:
    """(h, w) light in [0, 1]: cel bands of the key light on the normals (texture), or of the
    image's own smoothed lightness (plain images)."""
    if guides.normals is not None:
        return drawn.cel_shading(guides.normals, p.bands, 0.25)
    L = cv2.GaussianBlur(lab[..., 0] / 255.0, (0, 0), 3.0)
    if p.bands <= 0:
        return np.clip(L * 1.2, 0.0, 1.0)
    return np.clip(np.round(L * p.bands) / p.bands + 0.2, 0.0, 1.0)


def _lines(guides, grey: np.ndarray, p: StyleParams, scale: float) -> np.ndarray:
    """(h, w) float32 ink in [0, 1]: image edges (XDoG), landmark contours and creases, the strongest."""
    ink = p.lines_image * drawn.xdog(grey, scale)
    if guides.strokes is not None:
        ink = np.maximum(ink, p.lines_contour * guides.strokes)
    if guides.creases is not None:
        ink = np.maximum(ink, p.lines_crease * 0.6 * guides.creases)
    return ink * guides.covered


def _ink_over(base: np.ndarray, lines: np.ndarray, p: StyleParams) -> np.ndarray:
    ink = np.asarray(p.ink, np.float32) / 255.0
    return base * (1.0 - lines[..., None]) + ink * lines[..., None]


def _finish_cel(base, lines, dark, p, scale, seed):
    return _ink_over(base.astype(np.float32), lines, p)


def _finish_comic(base, lines, dark, p, scale, seed):
    dots = drawn.halftone(np.clip((dark - 0.45) * 1.5, 0.0, 0.8), scale)
    return _ink_over(base.astype(np.float32), np.maximum(lines, 0.45 * dots), p)


def _finish_ink(base, lines, dark, p, scale, seed):
    """Sepia ink and a light wash of the flat colours on warm paper; the shadow side hatched."""
    wash = cv2.GaussianBlur(base, (0, 0), 2.0 * scale)
    grain = drawn.paper(base.shape[:2], scale, seed)[..., None]
    paper_tone = np.array([0.98, 0.94, 0.86], np.float32)
    out = (0.45 * paper_tone + 0.55 * wash) * grain
    hatch = drawn.hatching(np.clip(dark * 1.1 - 0.1, 0.0, 1.0), scale, seed)
    return _ink_over(out.astype(np.float32), np.clip(lines * 1.2 + 0.5 * hatch, 0.0, 1.0), p)


def _finish_watercolor(base, lines, dark, p, scale, seed):
    """Soft washes lightened towards the paper, pigment pooled at their borders, granulated."""
    grain = drawn.paper(base.shape[:2], scale, seed)
    wash = cv2.GaussianBlur(base, (0, 0), 4.0 * scale)
    paper_tone = np.array([0.98, 0.96, 0.92], np.float32)
    wash = 0.3 * paper_tone + 0.7 * wash
    pooled = wash * (1.0 - 0.22 * drawn.pigment_edges(base, scale)[..., None])
    granulated = pooled * (1.0 - 0.8 * (1.0 - grain))[..., None]
    soft_lines = cv2.GaussianBlur(lines, (0, 0), 0.7 * scale)
    return _ink_over(granulated.astype(np.float32), soft_lines, p)


def _finish_sketch(base, lines, dark, p, scale, seed):
    """Graphite on paper: the contours and edges drawn, the darker tones and the shadow side hatched,
    a quarter of the colour left as a coloured-pencil tint."""
    grey = cv2.GaussianBlur(cv2.cvtColor(base, cv2.COLOR_RGB2GRAY), (0, 0), 3.0 * scale)
    tone = np.clip(0.9 - grey * 1.2 + 0.5 * dark, 0.0, 1.0)
    graphite = drawn.hatching(tone, scale, seed)
    grain = drawn.paper(base.shape[:2], scale, seed)[..., None]
    paper_tone = np.array([0.96, 0.95, 0.92], np.float32)
    tint = 0.75 * paper_tone + 0.25 * base
    strokes = np.clip(0.55 * graphite + lines, 0.0, 1.0)
    return _ink_over((tint * grain).astype(np.float32), strokes, p)


_MEDIA = {"cel": _finish_cel, "comic": _finish_comic, "ink": _finish_ink, "watercolor": _finish_watercolor,
          "sketch": _finish_sketch}


class OnnxStylizer:
    """A user's image-to-image ONNX model: one input, (1, 3, H, W) or (1, H, W, 3) float32 RGB in
    [0, 1]; the first output must have the input's layout and size. Fixed H, W resize the image."""

    def __init__(self, session, name: str = "model"):
        self.session = session
        self.name = name
        inputs, outputs = session.get_inputs(), session.get_outputs()
        if len(inputs) != 1:
            raise InputError(f"ONNX style model {name}: needs exactly one input, has {len(inputs)}")
        shape = list(inputs[0].shape)
        if len(shape) != 4 or 3 not in (shape[1], shape[3]):
            raise InputError(f"ONNX style model {name}: input shape {shape} is not (1, 3, H, W) or (1, H, W, 3)")
        self.channels_first = shape[1] == 3
        hw = shape[2:4] if self.channels_first else shape[1:3]
        self.fixed = tuple(hw) if all(isinstance(d, int) and d > 0 for d in hw) else None
        self.input_name = inputs[0].name
        if not outputs:
            raise InputError(f"ONNX style model {name}: has no output")
        probe = np.full((1, 3, *(self.fixed or (64, 64))) if self.channels_first
                        else (1, *(self.fixed or (64, 64)), 3), 0.5, np.float32)
        try:
            result = session.run(None, {self.input_name: probe})[0]
        except Exception as exc:  # onnxruntime raises its own exception types for shape errors
            raise InputError(f"ONNX style model {name}: fails on a {probe.shape} input: {exc}") from exc
        if np.shape(result) != probe.shape:
            raise InputError(f"ONNX style model {name}: output shape {list(np.shape(result))} "
                             f"does not match input shape {list(probe.shape)}")

    def stylize(self, rgb: np.ndarray) -> np.ndarray:
        h, w = rgb.shape[:2]
        img = rgb if self.fixed is None else cv2.resize(rgb, self.fixed[::-1], interpolation=cv2.INTER_AREA)
        x = img.astype(np.float32)[None] / 255.0
        if self.channels_first:
            x = x.transpose(0, 3, 1, 2)
        y = np.asarray(self.session.run(None, {self.input_name: np.ascontiguousarray(x)})[0])
        if y.shape != x.shape:
            raise InputError(f"ONNX style model {self.name}: output shape {list(y.shape)} "
                             f"does not match input shape {list(x.shape)}")
        y = y[0].transpose(1, 2, 0) if self.channels_first else y[0]
        out = (np.clip(y, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        return out if self.fixed is None else cv2.resize(out, (w, h), interpolation=cv2.INTER_LINEAR)
