"""Named face regions (nose, chin, jaw, forehead, cheeks, eyes, mouth, brows) as vertex index sets.

Regions are defined once on the 468 MediaPipe landmarks of the builtin shape (`landmark_regions`) and
carried to any pack's mesh through its landmark correspondence (`propagate_regions`: each vertex takes
the regions of its nearest landmark). Packs store the result in meta["regions"]; `region_vertex_sets`
reads it. Regions may overlap at their borders; not every vertex belongs to one.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from magicmirror.facemodel import anatomy as an
from magicmirror.facemodel.anatomy import Anatomy
from magicmirror.facemodel.pack import FaceModel

REGION_NAMES = ("nose", "chin", "jaw", "forehead", "cheeks", "eyes", "mouth", "brows")


def _near(points: np.ndarray, idx: np.ndarray, radius: float) -> np.ndarray:
    d = np.linalg.norm(points[:, None, :] - points[None, idx, :], axis=2).min(axis=1)
    return d <= radius


def landmark_regions(points: np.ndarray, a: Anatomy) -> dict[str, np.ndarray]:
    """(468, 3) landmark positions, cm, model frame -> {region: sorted landmark indices}."""
    p = np.asarray(points, dtype=np.float64)
    x, y = p[:, 0], p[:, 1]
    eye_idx = np.concatenate([s.upper_lid for s in (a.left, a.right)] + [s.lower_lid for s in (a.left, a.right)]
                             + [[a.left.eye_inner, a.left.eye_outer, a.right.eye_inner, a.right.eye_outer]])
    brow_idx = np.concatenate([a.left.brow, a.right.brow])
    eyes = _near(p, eye_idx, 0.7)
    brows = _near(p, brow_idx, 0.7) & ~eyes
    mouth = _near(p, a.lips, 0.7)
    ala_x = abs(p[an.ALA_L, 0])
    bridge = (np.abs(x) <= 0.8 * ala_x) & (y < p[an.GLABELLA, 1]) & (y > p[an.NOSE_TIP, 1])
    nose = (_near(p, a.nose, 0.6) | bridge) & ~eyes & ~mouth
    corner_y = p[[an.MOUTH_CORNER_L, an.MOUTH_CORNER_R], 1].mean()
    chin_w = abs(p[an.MOUTH_CORNER_L, 0]) * 0.9
    below_lip = y < p[an.LOWER_LIP_BOTTOM, 1] - 0.2
    chin = below_lip & (np.abs(x) <= chin_w) & ~mouth
    jaw = (y < corner_y + 0.5) & (np.abs(x) > chin_w) & ~mouth
    forehead = (y > p[brow_idx, 1].max() + 0.2) & ~brows
    lower_lid_y = p[np.concatenate([a.left.lower_lid, a.right.lower_lid]), 1].min()
    cheeks = ((y <= lower_lid_y) & (y >= corner_y) & (np.abs(x) > ala_x)) & ~(eyes | nose | mouth | jaw)
    masks = {"nose": nose, "chin": chin, "jaw": jaw, "forehead": forehead, "cheeks": cheeks,
             "eyes": eyes, "mouth": mouth, "brows": brows}
    return {k: np.nonzero(masks[k])[0].astype(np.int32) for k in REGION_NAMES}


def propagate_regions(vertices: np.ndarray, landmarks: np.ndarray, regions: dict[str, np.ndarray],
                      cutoff: float = 2.0) -> dict[str, np.ndarray]:
    """Each mesh vertex (n, 3) takes the regions of its nearest landmark (468, 3) within `cutoff` cm;
    forehead also takes vertices above the highest forehead landmark within its x-span."""
    dist, nearest = cKDTree(landmarks).query(vertices)
    out = {}
    for name, idx in regions.items():
        member = np.zeros(len(landmarks), dtype=bool)
        member[idx] = True
        mask = member[nearest] & (dist <= cutoff)
        if name == "forehead" and len(idx):
            top = landmarks[idx]
            mask |= (vertices[:, 1] > top[:, 1].max()) & (np.abs(vertices[:, 0]) <= np.abs(top[:, 0]).max())
        out[name] = np.nonzero(mask)[0].astype(np.int32)
    return out


def region_vertex_sets(model: FaceModel) -> dict[str, np.ndarray]:
    """{region name: (k,) int32 vertex indices} for REGION_NAMES, from the pack's meta["regions"]."""
    stored = model.meta.get("regions")
    if not stored:
        raise KeyError(f"face model {model.name} has no regions (meta['regions']); rebuild the pack")
    return {k: np.asarray(stored[k], dtype=np.int32) for k in REGION_NAMES}
