"""The ICT pack: ICT-FaceKit Light's face region as a FaceModel, registered once to MediaPipe's 468
landmarks.

Source arrays (README beside the file): cm, +Y up, +Z out of the face, already the model frame.
Kept: the face region (vertices [0, 9409) and its polygons), 100 identity modes, 53 expressions
(already ARKit names with _L/_R; reordered to arkit.NAMES), per-corner UVs. Registration: the builtin
neutral is aligned to ICT's neutral by a similarity on the inner iBUG-68 landmarks (ICT lists its 68
landmark vertices; magicmirror.perception.ibug68 maps MediaPipe points to iBUG-68); then, alternating,
ICT's identity is fitted to it, it is deformed onto that fitted surface by non-rigid ICP (pulled
weakly towards ICT's 68 points), and each of its 468 points takes its closest surface point, whose
triangle and barycentric weights are kept for the average face (register_landmarks).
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
# Chosen by how well ICT then explains real MediaPipe landmarks (fixture photos, fit residual
# 0.038 IOD vs 0.042 with weights 10/1, which match ICT's own 68 points more closely).
INNER_WEIGHT, JAW_WEIGHT = 2.0, 0.2
REGISTRATION_ROUNDS = 3
# Bump when the build changes, so cached packs are rebuilt (library.build_ict_cache checks it).
BUILD_VERSION = 2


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
                       ict_landmarks68: np.ndarray, ict_identity: np.ndarray) -> dict:
    """Map the builtin's 468 landmarks onto the ICT surface.

    The builtin neutral is a real face (the astronaut's) and ICT's neutral is an average one, so the
    ICT identity is fitted to the builtin first (ICP onto the fitted surface then slides less), and
    the correspondence found on that surface is used on the average one. Alternates 3 times:
    fit identity + similarity to the current landmark points; non-rigid ICP of the builtin onto the
    fitted surface (pulled weakly towards its 68 landmark vertices); closest points.

    ict_neutral (n, 3), ict_identity (k, n, 3) cm; ict_triangles (f, 3); ict_landmarks68 (68,).
    Returns dict: triangles (468,) int32, barycentric (468, 3) float32, points (468, 3) cm on the
    average ICT face, error68_cm / error51_cm (mean distance between ICT's 68 (inner 51) landmark
    vertices and the registered points through IBUG68_FROM_MESH), similarity_scale.
    """
    mp68 = np.asarray(IBUG68_FROM_MESH)
    src = builtin.neutral.astype(np.float64)
    scale, rot, t = similarity(src[mp68[_INNER68]], ict_neutral[ict_landmarks68][_INNER68])
    target = scale * src @ rot.T + t
    _, tri, bary = Surface(ict_neutral, ict_triangles).closest(target)
    weights = np.where(np.arange(68) < 17, JAW_WEIGHT, INNER_WEIGHT)
    for _ in range(REGISTRATION_ROUNDS):
        coeffs, target = _fit_identity(ict_neutral, ict_identity, ict_triangles, tri, bary, target)
        fitted = ict_neutral + np.tensordot(coeffs, ict_identity, axes=1)
        surface = Surface(fitted, ict_triangles)
        moved = nonrigid_icp(target, builtin.triangles, surface, mp68, fitted[ict_landmarks68],
                             landmark_weight=weights)
        _, tri, bary = surface.closest(moved)
    points = np.einsum("lcd,lc->ld", ict_neutral[ict_triangles[tri]], bary)
    err = np.linalg.norm(points[mp68] - ict_neutral[ict_landmarks68], axis=1)
    return {"triangles": tri, "barycentric": bary.astype(np.float32), "points": points,
            "error68_cm": float(err.mean()), "error51_cm": float(err[_INNER68].mean()),
            "similarity_scale": scale}


def _fit_identity(neutral, identity, triangles, tri, bary, points, reg: float = 1.0):
    """Identity coefficients (k,) of the ICT face whose landmarks (tri, bary) best match `points`
    (468, 3) up to a similarity (ridge `reg`, coefficients ~ N(0, 1)); returns them and the points
    moved into that face's frame."""
    def at(x):
        return np.einsum("...lcd,lc->...ld", x[..., triangles[tri], :], bary)

    base, modes = at(neutral), at(identity)  # (468, 3), (k, 468, 3)
    a = modes.reshape(len(modes), -1).T
    coeffs = np.zeros(len(modes))
    for _ in range(3):
        s, r, t = similarity(points, base + np.tensordot(coeffs, modes, axes=1))
        moved = s * points @ r.T + t
        coeffs = np.linalg.solve(a.T @ a + reg * np.eye(len(modes)), a.T @ (moved - base).ravel())
    return coeffs, moved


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
    identity = arrays["identity_modes"][:, :n].astype(np.float64)
    reg = register_landmarks(builtin, neutral, triangles, lm68, identity)
    regions = propagate_regions(neutral, reg["points"],
                                {k: np.asarray(v) for k, v in builtin.meta["landmark_regions"].items()})
    return FaceModel(
        neutral=neutral.astype(np.float32),
        identity_modes=identity.astype(np.float32),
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


def build_ict_pack(npz_path: Path, builtin: FaceModel) -> FaceModel:
    """Read ICT-FaceKit Light's packed .npz (see its README) and build the ICT FaceModel registered
    onto the builtin pack (facemodel.library.load_builtin())."""
    path = Path(npz_path)
    try:
        with np.load(path, allow_pickle=False) as d:
            arrays = {k: d[k] for k in d.files}
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is not an ICT-FaceKit Light .npz: {exc}") from exc
    return ict_model_from_arrays(arrays, builtin)
