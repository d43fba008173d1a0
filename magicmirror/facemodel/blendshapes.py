"""A person's blendshape model F(w) = b0 + Σ w_i·deltas_i, and its blendshapes.npz file.

This is the contract between static modeling (writes it), tracking, translation and the services.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from magicmirror.errors import InputError


@dataclass(frozen=True)
class BlendshapeModel:
    """b0 (n, 3) float32 cm model frame; deltas (k, n, 3) float32 (b_i − b0); names k ARKit names;
    triangles (f, 3) int32; landmark_triangles (468,) int32 and landmark_barycentric (468, 3) float32
    locate MediaPipe's landmarks on the mesh; albedo (n,) float32 grey in [0, 1] (ones if unknown);
    face_model: the pack's name."""

    b0: np.ndarray
    deltas: np.ndarray
    names: tuple[str, ...]
    triangles: np.ndarray
    landmark_triangles: np.ndarray
    landmark_barycentric: np.ndarray
    albedo: np.ndarray
    face_model: str

    def evaluate(self, weights: np.ndarray) -> np.ndarray:
        """(k,) or (m, k) weights -> (n, 3) or (m, n, 3) vertices."""
        return self.b0 + np.tensordot(weights, self.deltas, axes=1)

    def landmarks(self, vertices: np.ndarray) -> np.ndarray:
        """(..., n, 3) vertices -> (..., 468, 3) landmark positions."""
        corners = vertices[..., self.triangles[self.landmark_triangles], :]
        return np.einsum("...lcd,lc->...ld", corners, self.landmark_barycentric)


_FIELDS = ("b0", "deltas", "triangles", "landmark_triangles", "landmark_barycentric", "albedo")


def save_blendshapes(model: BlendshapeModel, path: Path) -> None:
    tmp = path.with_name(path.name + ".part")
    with tmp.open("wb") as f:
        np.savez_compressed(f, **{k: getattr(model, k) for k in _FIELDS},
                            names=np.array(model.names), face_model=np.array(model.face_model))
    tmp.replace(path)


def load_blendshapes(path: Path) -> BlendshapeModel:
    """Read blendshapes.npz; InputError naming the file and the problem if it is missing or corrupt."""
    if not Path(path).is_file():
        raise InputError(f"{path}: no blendshapes.npz (is this an avatar folder?)")
    try:
        with np.load(path, allow_pickle=False) as d:
            m = BlendshapeModel(
                b0=d["b0"].astype(np.float32), deltas=d["deltas"].astype(np.float32),
                names=tuple(str(s) for s in d["names"]), triangles=d["triangles"].astype(np.int32),
                landmark_triangles=d["landmark_triangles"].astype(np.int32),
                landmark_barycentric=d["landmark_barycentric"].astype(np.float32),
                albedo=d["albedo"].astype(np.float32), face_model=str(d["face_model"]),
            )
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(f"{path} is corrupt or not a blendshapes file: {exc}") from exc
    n = m.b0.shape[0]
    if m.deltas.shape != (len(m.names), n, 3) or int(m.triangles.max(initial=0)) >= n:
        raise InputError(f"{path}: inconsistent shapes (b0 {m.b0.shape}, deltas {m.deltas.shape})")
    return m
