"""3D style translation (paper 5.2): regular face meshes to caricatures with a VAE-CycleGAN.

Serving (ONNX Runtime, no torch): `Translator` (serving), `LatentSmoother` / `apply_strength`
(smoothing), `caricature_avatar` / `translate_avatar_sequence` (avatar). Training (torch) lives in
data, hierarchy, networks, losses, training, export; baselines and metrics serve the benchmark.
"""

from magicmirror.translation.avatar import caricature_avatar, translate_avatar_sequence
from magicmirror.translation.serving import Translator
from magicmirror.translation.smoothing import LatentSmoother, apply_strength

__all__ = ["LatentSmoother", "Translator", "apply_strength", "caricature_avatar", "translate_avatar_sequence"]
