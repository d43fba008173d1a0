"""The face-model pack: one .npz format for every topology (builtin 468-vertex, ICT-FaceKit, ...).

Model frame (docs/conventions.md): right-handed, centimetres, +Y up, +Z out of the face towards
the viewer, +X towards the subject's left. Everything downstream is topology-agnostic and reads
only this structure.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from magicmirror.errors import InputError


@dataclass(frozen=True)
class FaceModel:
    """A linear face model with a landmark correspondence to MediaPipe's 468 points.

    neutral:             (n, 3) float32, cm, model frame
    identity_modes:      (k_id, n, 3) float32; coefficients ~ N(0, 1) give plausible people
    expression_modes:    (k_exp, n, 3) float32; weights in [0, 1]
    expression_names:    k_exp ARKit names (magicmirror.facemodel.arkit.NAMES order where present)
    triangles:           (f, 3) int32 vertex indices, counter-clockwise seen from outside
    uv:                  (n_uv, 2) float32 in [0, 1], v up; triangle_uv (f, 3) int32 indexes it
    landmark_triangles:  (468,) int32 triangle holding each MediaPipe landmark
    landmark_barycentric:(468, 3) float32 barycentric weights of the landmark in that triangle
    meta:                units, source, license, name
    """

    neutral: np.ndarray
    identity_modes: np.ndarray
    expression_modes: np.ndarray
    expression_names: tuple[str, ...]
    triangles: np.ndarray
    uv: np.ndarray
    triangle_uv: np.ndarray
    landmark_triangles: np.ndarray
    landmark_barycentric: np.ndarray
    meta: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return str(self.meta.get("name", "unnamed"))

    @property
    def n_vertices(self) -> int:
        return int(self.neutral.shape[0])

    def landmark_vertices(self, vertices: np.ndarray) -> np.ndarray:
        """(..., n, 3) mesh vertices -> (..., 468, 3) landmark positions by barycentric interpolation."""
        corners = vertices[..., self.triangles[self.landmark_triangles], :]  # (..., 468, 3, 3)
        return np.einsum("...lcd,lc->...ld", corners, self.landmark_barycentric)

    def shape(self, identity: np.ndarray | None = None, expression: np.ndarray | None = None) -> np.ndarray:
        """(n, 3) vertices for identity coefficients (k_id,) and expression weights (k_exp,)."""
        v = self.neutral.astype(np.float64).copy()
        if identity is not None:
            v += np.tensordot(identity, self.identity_modes, axes=1)
        if expression is not None:
            v += np.tensordot(expression, self.expression_modes, axes=1)
        return v.astype(np.float32)

    def validate(self) -> None:
        n = self.n_vertices
        checks = [
            (self.neutral.ndim == 2 and self.neutral.shape[1] == 3, "neutral must be (n, 3)"),
            (self.identity_modes.shape[1:] == (n, 3), "identity_modes must be (k, n, 3)"),
            (self.expression_modes.shape[1:] == (n, 3), "expression_modes must be (k, n, 3)"),
            (len(self.expression_names) == self.expression_modes.shape[0], "one name per expression"),
            (self.triangles.ndim == 2 and self.triangles.shape[1] == 3, "triangles must be (f, 3)"),
            (int(self.triangles.max(initial=0)) < n and int(self.triangles.min(initial=0)) >= 0,
             "triangle index out of range"),
            (self.triangle_uv.shape == self.triangles.shape, "triangle_uv must match triangles"),
            (self.landmark_triangles.shape == (468,), "landmark_triangles must be (468,)"),
            (self.landmark_barycentric.shape == (468, 3), "landmark_barycentric must be (468, 3)"),
        ]
        checks += [
            (int(self.triangle_uv.max(initial=0)) < len(self.uv) and int(self.triangle_uv.min(initial=0)) >= 0,
             "triangle_uv index out of range"),
            (int(self.landmark_triangles.max(initial=0)) < len(self.triangles)
             and int(self.landmark_triangles.min(initial=0)) >= 0, "landmark_triangles index out of range"),
            (bool(np.allclose(self.landmark_barycentric.sum(axis=-1), 1.0, atol=1e-3)),
             "landmark_barycentric rows must sum to 1"),
        ]
        for ok, message in checks:
            if not ok:
                raise InputError(f"face model {self.name}: {message}")


_ARRAYS = ("neutral", "identity_modes", "expression_modes", "triangles", "uv", "triangle_uv",
           "landmark_triangles", "landmark_barycentric")


def save_npz_atomic(path: Path, **arrays: Any) -> None:
    """Write a compressed .npz atomically (a uniquely named temporary file beside it, then rename),
    so that concurrent writers of the same cache file cannot clash and readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".part")
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **arrays)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def save_pack(model: FaceModel, path: Path) -> None:
    """Write a pack atomically (save_npz_atomic)."""
    model.validate()
    save_npz_atomic(path, **{k: getattr(model, k) for k in _ARRAYS},
                    expression_names=np.array(model.expression_names), meta=np.array(json.dumps(model.meta)))


def load_pack(path: Path) -> FaceModel:
    """Read a pack; InputError naming the file if it is not one."""
    try:
        with np.load(path, allow_pickle=False) as d:
            model = FaceModel(
                neutral=d["neutral"].astype(np.float32),
                identity_modes=d["identity_modes"].astype(np.float32),
                expression_modes=d["expression_modes"].astype(np.float32),
                expression_names=tuple(str(s) for s in d["expression_names"]),
                triangles=d["triangles"].astype(np.int32),
                uv=d["uv"].astype(np.float32),
                triangle_uv=d["triangle_uv"].astype(np.int32),
                landmark_triangles=d["landmark_triangles"].astype(np.int32),
                landmark_barycentric=d["landmark_barycentric"].astype(np.float32),
                meta=json.loads(str(d["meta"])),
            )
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path} is not a face-model pack: {exc}") from exc
    model.validate()
    return model
