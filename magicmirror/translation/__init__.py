"""3D style translation (paper 5.2): regular face meshes to caricatures with a VAE-CycleGAN.

Serving (ONNX Runtime, no torch): `Translator` (serving; codes anchored to the session's neutral
face, anchoring; the caricature's identity from a named shape style, styles), `LatentSmoother` /
`apply_strength` (smoothing; fold-safe above strength 1),
`caricature_avatar`, `translate_weights` (avatar). Training (torch) lives in
data, hierarchy, networks, losses, training, export; baselines and metrics serve the benchmark.

Weights: the builtin pack's are shipped in magicmirror/data/translation/builtin (trained on our own
generated builtin data). Any other pack's (ICT) are trained on demand with
`magicmirror train --face-model ict` into <cache>/translation/<name> and never shipped; this package
reads no settings, so callers pass `weights_dir=weights_dir_for(name, settings.cache_dir)`.
"""

from magicmirror.translation.avatar import caricature_avatar, translate_weights
from magicmirror.translation.serving import Translator, weights_dir_for
from magicmirror.translation.smoothing import LatentSmoother, apply_strength

__all__ = ["LatentSmoother", "Translator", "apply_strength", "caricature_avatar", "translate_weights",
           "weights_dir_for"]
