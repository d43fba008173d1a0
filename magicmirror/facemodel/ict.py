"""The ICT pack: ICT-FaceKit Light's face region as a FaceModel, registered once to MediaPipe's 468
landmarks.

Source arrays (README beside the file): cm, +Y up, +Z out of the face, already the model frame.
Kept: the face region (vertices [0, 9409) and its polygons), 100 identity modes, 53 expressions
(already ARKit names with _L/_R; reordered to arkit.NAMES), per-corner UVs. Registration: the builtin
neutral is aligned to ICT's neutral by a similarity on the inner iBUG-68 landmarks (ICT lists its 68
landmark vertices; magicmirror.perception.ibug68 maps MediaPipe points to iBUG-68), deformed onto the
ICT surface by non-rigid ICP (which also pulls the 68 points onto ICT's), and each of its 468 points
takes its closest ICT surface point.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import NAMES
from magicmirror.facemodel.pack import FaceModel
from magicmirror.facemodel.regions import propagate_regions
from magicmirror.facemodel.registration import nonrigid_icp, similarity
from magicmirror.facemodel.surface import Surface
from magicmirror.perception.ibug68 import IBUG68_FROM_MESH

_INNER68 = np.arange(17, 68)  # brows, nose, eyes, mouth: the jaw points are silhouette-defined
# ICP landmark weights (relative to the closest-point term): the inner points are well defined on
# both meshes; the jaw points only loosely (MediaPipe's are 2D-silhouette points), so they get less.
INNER_WEIGHT, JAW_WEIGHT = 10.0, 1.0
# Bump when the build changes, so cached packs are rebuilt (library.build_ict_cache checks it).
BUILD_VERSION = 1


def builtin_digest(builtin: FaceModel) -> str:
    """Identifies the builtin neutral/topology an ICT pack was registered against."""
    h = hashlib.sha256(np.ascontiguousarray(builtin.neutral, dtype=np.float32).tobytes())
    h.update(np.ascontiguousarray(builtin.triangles, dtype=np.int32).tobytes())
    return h.hexdigest()[:16]


def build_stamp(builtin: FaceModel) -> dict:
    return {"version": BUILD_VERSION, "builtin_digest": builtin_digest(builtin)}
_REQUIRED = ("neutral", "identity_modes", "expression_modes", "expression_names", "uv", "triangles",
             "triangle_uv", "triangle_polygon", "landmarks_multipie68", "region_names", "region_ranges")


def face_region(arrays: dict) -> tuple[np.ndarray, np.ndarray]:
    """(vertex end, triangle mask) of the 'face' region."""
    names = [str(s) for s in arrays["region_names"]]
    v0, v1, p0, p1 = (int(x) for x in arrays["region_ranges"][names.index("face")])
    poly = arrays["triangle_polygon"]
    mask = (poly >= p0) & (poly < p1)
    if v0 != 0 or arrays["triangles"][mask].max() >= v1:
        raise InputError("ICT-FaceKit: the face region's polygons use vertices outside it")
    return v1, mask


def register_landmarks(builtin: FaceModel, ict_neutral: np.ndarray, ict_triangles: np.ndarray,
                       ict_landmarks68: np.ndarray) -> dict:
    """Map the builtin's 468 landmarks onto the ICT surface.

    Returns dict: triangles (468,) int32, barycentric (468, 3) float32, points (468, 3) cm,
    error68_cm / error51_cm (mean distance between ICT's 68 (inner 51) landmark vertices and the
    registered points through IBUG68_FROM_MESH), similarity_scale.
    """
    mp68 = np.asarray(IBUG68_FROM_MESH)
    src = builtin.neutral.astype(np.float64)
    dst68 = ict_neutral[ict_landmarks68]
    scale, rot, t = similarity(src[mp68[_INNER68]], dst68[_INNER68])
    aligned = scale * src @ rot.T + t
    surface = Surface(ict_neutral, ict_triangles)
    weights = np.where(np.arange(68) < 17, JAW_WEIGHT, INNER_WEIGHT)
    fitted = nonrigid_icp(aligned, builtin.triangles, surface, mp68, dst68, landmark_weight=weights)
    points, tri, bary = surface.closest(fitted)
    err = np.linalg.norm(points[mp68] - dst68, axis=1)
    return {"triangles": tri, "barycentric": bary.astype(np.float32), "points": points,
            "error68_cm": float(err.mean()), "error51_cm": float(err[_INNER68].mean()),
            "similarity_scale": scale}


def ict_model_from_arrays(arrays: dict, builtin: FaceModel) -> FaceModel:
    """Build the ICT FaceModel from the source arrays (a dict of numpy arrays) and the builtin pack."""
    missing = [k for k in _REQUIRED if k not in arrays]
    if missing:
        raise InputError(f"ICT-FaceKit source lacks arrays {missing}")
    n, tri_mask = face_region(arrays)
    triangles = arrays["triangles"][tri_mask].astype(np.int32)
    used_uv, triangle_uv = np.unique(arrays["triangle_uv"][tri_mask], return_inverse=True)
    names = [str(s) for s in arrays["expression_names"]]
    if sorted(names) != sorted(NAMES):
        raise InputError(f"ICT-FaceKit expressions differ from the ARKit vocabulary: "
                         f"{sorted(set(names) ^ set(NAMES))}")
    order = [names.index(k) for k in NAMES]
    neutral = arrays["neutral"][:n].astype(np.float64)
    lm68 = arrays["landmarks_multipie68"].astype(np.int64)
    reg = register_landmarks(builtin, neutral, triangles, lm68)
    regions = propagate_regions(neutral, reg["points"],
                                {k: np.asarray(v) for k, v in builtin.meta["landmark_regions"].items()})
    return FaceModel(
        neutral=neutral.astype(np.float32),
        identity_modes=arrays["identity_modes"][:, :n].astype(np.float32),
        expression_modes=arrays["expression_modes"][order][:, :n].astype(np.float32),
        expression_names=NAMES,
        triangles=triangles,
        uv=arrays["uv"][used_uv].astype(np.float32),
        triangle_uv=triangle_uv.reshape(-1, 3).astype(np.int32),
        landmark_triangles=reg["triangles"],
        landmark_barycentric=reg["barycentric"],
        meta={
            "name": "ict", "units": "cm", "frame": "model: +X subject's left, +Y up, +Z to viewer",
            "source": "ICT-FaceKit (USC Institute for Creative Technologies), FaceXModel, face region",
            "license": "MIT (ICT-FaceKit)",
            "landmark_registration": {"error68_cm": reg["error68_cm"], "error51_cm": reg["error51_cm"],
                                      "similarity_scale": reg["similarity_scale"]},
            "landmarks68": lm68.tolist(), "build": build_stamp(builtin),
            "regions": {k: v.tolist() for k, v in regions.items()},
            "landmark_regions": builtin.meta["landmark_regions"],
        },
    )


def build_ict_pack(npz_path: Path, builtin: FaceModel | None = None) -> FaceModel:
    """Read ICT-FaceKit Light's packed .npz (see its README) and build the registered ICT FaceModel."""
    from magicmirror.facemodel.library import load_builtin

    path = Path(npz_path)
    try:
        with np.load(path, allow_pickle=False) as d:
            arrays = {k: d[k] for k in d.files}
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is not an ICT-FaceKit Light .npz: {exc}") from exc
    return ict_model_from_arrays(arrays, builtin or load_builtin())
