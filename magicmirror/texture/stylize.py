"""2D caricature stylization of each view before fusion (paper Sec. 4.2, in place of CariStyGAN).

No pretrained CariStyGAN can be had here, so two backends share one interface,
`Stylizer.stylize(rgb) -> rgb` on (h, w, 3) uint8 RGB images of any size:
- BuiltinStylizer: edge-preserving abstraction (bilateral filtering), colour quantization
  (uniform in CIELAB, so every view gets the same palette: the texels of different views must agree
  for the Eq. 4 seams to be cheap), ink lines (adaptive threshold of the smoothed luminance) and
  colour-statistics transfer (Reinhard et al., per channel in Lab) towards a reference caricature.
- OnnxStylizer: any image-to-image ONNX model (onnxruntime); input and output shapes are checked
  when it is loaded (style_spec.py loads the file).
Lengths in pixels are given for a 512-pixel image and scale with the image's longest side.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import cv2
import numpy as np

from magicmirror.errors import InputError


class Stylizer(Protocol):
    def stylize(self, rgb: np.ndarray) -> np.ndarray:
        """(h, w, 3) uint8 RGB -> (h, w, 3) uint8 RGB of the same size."""


class IdentityStylizer:
    """`--style none`: the photo texture."""

    def stylize(self, rgb: np.ndarray) -> np.ndarray:
        return rgb


@dataclass(frozen=True)
class StyleParams:
    """smooth_passes: bilateral passes (0 = none); smooth_sigma: colour sigma (0-255 scale);
    levels_l / levels_ab: quantization steps of L and of a, b (0 = none); line_strength in [0, 1]
    (0 = no ink); line_block: adaptive-threshold window (px at 512); saturation: chroma gain;
    transfer: blend in [0, 1] towards the reference's Lab statistics (ref_mean, ref_std (3,));
    auto_tone: stretch lightness and neutralize a colour cast first (drawn caricatures are bright
    and clean even when the photos are dim or tinted)."""

    smooth_passes: int = 2
    smooth_sigma: float = 40.0
    levels_l: int = 8
    levels_ab: int = 0
    line_strength: float = 0.8
    line_block: int = 9
    saturation: float = 1.2
    transfer: float = 0.0
    ref_mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ref_std: tuple[float, float, float] = (1.0, 1.0, 1.0)
    auto_tone: bool = True


NAMED_STYLES: dict[str, StyleParams] = {
    "comic": StyleParams(smooth_passes=2, levels_l=7, levels_ab=12, line_strength=0.85, saturation=1.35),
    "watercolor": StyleParams(smooth_passes=4, smooth_sigma=60.0, levels_l=0, line_strength=0.25,
                              line_block=15, saturation=1.25),
    "ink": StyleParams(smooth_passes=2, levels_l=4, line_strength=1.0, line_block=7, saturation=0.35),
    "pop": StyleParams(smooth_passes=3, levels_l=5, levels_ab=6, line_strength=0.7, saturation=1.9),
    "pastel": StyleParams(smooth_passes=3, smooth_sigma=50.0, levels_l=10, line_strength=0.4,
                          saturation=0.8, transfer=0.6, ref_mean=(185.0, 136.0, 140.0),
                          ref_std=(30.0, 6.0, 8.0)),
}


def lab_statistics(rgb: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per-channel mean and std of an (h, w, 3) uint8 RGB image in OpenCV's 8-bit Lab."""
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).reshape(-1, 3).astype(np.float64)
    return tuple(lab.mean(axis=0)), tuple(np.maximum(lab.std(axis=0), 1.0))


def reference_params(reference: np.ndarray, base: StyleParams = NAMED_STYLES["comic"]) -> StyleParams:
    """The base style with full colour-statistics transfer from a (h, w, 3) uint8 RGB reference."""
    mean, std = lab_statistics(reference)
    return replace(base, transfer=1.0, ref_mean=mean, ref_std=std)


def random_params(seed: int) -> StyleParams:
    """A seeded random style: abstraction, palette, ink and a random target colour mood."""
    rng = np.random.default_rng(seed)
    return StyleParams(
        smooth_passes=int(rng.integers(1, 5)), smooth_sigma=float(rng.uniform(25, 70)),
        levels_l=int(rng.choice([0, 4, 5, 6, 8, 10])), levels_ab=int(rng.choice([0, 6, 10, 16])),
        line_strength=float(rng.uniform(0.0, 1.0)), line_block=int(rng.choice([7, 9, 13, 17])),
        saturation=float(rng.uniform(0.5, 1.9)), transfer=float(rng.uniform(0.3, 0.8)),
        ref_mean=(float(rng.uniform(120, 200)), float(rng.uniform(118, 150)), float(rng.uniform(118, 160))),
        ref_std=(float(rng.uniform(25, 60)), float(rng.uniform(4, 14)), float(rng.uniform(4, 14))),
    )


class BuiltinStylizer:
    """The built-in caricature look; deterministic for given params."""

    def __init__(self, params: StyleParams):
        self.params = params

    def stylize(self, rgb: np.ndarray) -> np.ndarray:
        p = self.params
        scale = max(rgb.shape[:2]) / 512.0
        img = rgb
        for _ in range(p.smooth_passes):
            img = cv2.bilateralFilter(img, max(3, int(round(5 * scale)) | 1), p.smooth_sigma, 5.0 * scale)
        lab = cv2.cvtColor(img, cv2.COLOR_RGB2LAB).astype(np.float32)
        if p.auto_tone:
            lab = _auto_tone(lab)
        if p.transfer > 0:
            lab = _transfer(lab, p)
        lab[..., 1:] = 128.0 + (lab[..., 1:] - 128.0) * p.saturation
        if p.levels_l:
            lab[..., 0] = _quantize(lab[..., 0], 255.0 / p.levels_l)
        if p.levels_ab:
            lab[..., 1:] = 128.0 + _quantize(lab[..., 1:] - 128.0, 255.0 / p.levels_ab, centred=True)
        out = cv2.cvtColor(np.clip(lab, 0, 255).astype(np.uint8), cv2.COLOR_LAB2RGB)
        if p.line_strength > 0:
            out = _ink(out, img, p, scale)
        return out


def _quantize(x: np.ndarray, step: float, centred: bool = False) -> np.ndarray:
    """Uniform quantization; centred keeps 0 a level (neutral a, b stay grey)."""
    return np.round(x / step) * step if centred else (np.floor(x / step) + 0.5) * step


def _auto_tone(lab: np.ndarray) -> np.ndarray:
    """Lightness 2nd-98th percentile to [25, 240]; the median chroma of the brighter half (the
    lit face, mostly) moved to a warm neutral skin tone."""
    L = lab[..., 0]
    lo, hi = np.percentile(L, [2, 98])
    out = lab.copy()
    out[..., 0] = np.clip((L - lo) * (215.0 / max(hi - lo, 1.0)) + 25.0, 0, 255)
    bright = L >= np.median(L)
    cast = np.median(lab[bright][:, 1:], axis=0) - np.array([136.0, 140.0], np.float32)
    out[..., 1:] -= cast
    return out


def _transfer(lab: np.ndarray, p: StyleParams) -> np.ndarray:
    """Reinhard colour transfer: match per-channel Lab mean and std to the reference, blended."""
    flat = lab.reshape(-1, 3)
    mean, std = flat.mean(axis=0), np.maximum(flat.std(axis=0), 1.0)
    moved = (lab - mean) * (np.asarray(p.ref_std) / std) + np.asarray(p.ref_mean)
    return (1.0 - p.transfer) * lab + p.transfer * moved


def _ink(out: np.ndarray, smoothed: np.ndarray, p: StyleParams, scale: float) -> np.ndarray:
    """Darken along edges found by an adaptive threshold of the smoothed luminance."""
    grey = cv2.medianBlur(cv2.cvtColor(smoothed, cv2.COLOR_RGB2GRAY), 5)
    block = max(3, int(round(p.line_block * scale)) | 1)
    lines = cv2.adaptiveThreshold(grey, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY, block, 4)
    ink = (255 - lines).astype(np.float32) / 255.0
    ink = cv2.GaussianBlur(ink, (0, 0), 0.6 * scale) * p.line_strength
    return (out.astype(np.float32) * (1.0 - ink[..., None])).astype(np.uint8)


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
