"""Generates the builtin face-model pack (468-vertex MediaPipe topology) from what any machine has.

Sources: MediaPipe's published tessellation and contour edges (face_mesh_connections.py, read as
data) and the landmark model's output on scikit-image's public-domain astronaut photo. Steps:
model frame and scale (inter-ocular distance 6.3 cm), pose removed with the mirror plane, exact
symmetrization, the expression shapes authored on it (builtin_expressions), neutralization of the
astronaut's smile with those shapes, the identity modes (builtin_identity), a UV map (uv.face_uv) and
the identity landmark correspondence. Deterministic; a few seconds.

    python -m magicmirror.facemodel.builtin_generator OUT.npz   (or `magicmirror pack build-builtin`)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from magicmirror.facemodel import anatomy as an
from magicmirror.facemodel.anatomy import Anatomy, build_anatomy
from magicmirror.facemodel.arkit import NAMES
from magicmirror.facemodel.builtin_expressions import ExpressionAuthor
from magicmirror.facemodel.builtin_identity import identity_modes
from magicmirror.facemodel.pack import FaceModel
from magicmirror.facemodel.regions import landmark_regions
from magicmirror.facemodel.symmetry import mirror_pairing, symmetrize, symmetry_frame
from magicmirror.facemodel.topology import Connections, triangulate_edges
from magicmirror.facemodel.uv import face_uv

INTEROCULAR_CM = 6.3
# Neutral-mouth targets: corners 1 mm below the stomion, and the inner-lip points 2 mm apart, which is
# where MediaPipe puts them on closed relaxed lips (they trace the inner edge of the vermilion).
LIP_CONTACT_CM = 0.20
CORNER_DROP_CM = 0.10
# Adult averages: mouth width (cheilion to cheilion) ~0.83 x interpupillary distance; palpebral
# fissure height ~0.32 x its width. The astronaut's broad smile widens the mouth and narrows the eyes.
MOUTH_WIDTH_IOD = 0.83
EYE_APERTURE_RATIO = 0.32
# MediaPipe's contour sets (its LEFT is the subject's left, as here); irises (468-477) are not in the mesh.
CONTOURS = {"lips": "FACEMESH_LIPS", "left_eye": "FACEMESH_LEFT_EYE", "right_eye": "FACEMESH_RIGHT_EYE",
            "left_brow": "FACEMESH_LEFT_EYEBROW", "right_brow": "FACEMESH_RIGHT_EYEBROW",
            "nose": "FACEMESH_NOSE", "oval": "FACEMESH_FACE_OVAL"}
NEUTRALIZERS = ("mouthClose", "mouthSmile", "mouthUpperUp", "mouthLowerDown", "mouthStretch",
                "mouthPucker", "eyeSquint", "cheekSquint")


def landmarks_to_model(points: np.ndarray) -> np.ndarray:
    """(468, 3) image-space landmarks (x right, y down, z away from the camera) -> model-frame axes
    (+X image right = subject's left in a non-mirrored photo, +Y up, +Z towards the viewer)."""
    return np.asarray(points, dtype=np.float64) * np.array([1.0, -1.0, -1.0])


def eye_centres(points: np.ndarray, a: Anatomy) -> tuple[np.ndarray, np.ndarray]:
    """Centroids of the left and right eye contours, (3,) each."""
    def centre(side):
        return points[np.concatenate([side.upper_lid, side.lower_lid, [side.eye_inner, side.eye_outer]])].mean(0)
    return centre(a.left), centre(a.right)


def canonical_shape(raw: np.ndarray, conn: Connections) -> tuple[np.ndarray, np.ndarray, Anatomy]:
    """Posed landmarks (model-frame axes, any scale) -> symmetric shape in cm, the pairing, the anatomy."""
    p = raw - raw.mean(axis=0)
    sigma = mirror_pairing(p)
    for _ in range(3):
        rot, centre = symmetry_frame(p, sigma, up=(an.CHIN, an.FOREHEAD_TOP))
        p = (p - centre) @ rot.T
        sigma = mirror_pairing(p)
    a = build_anatomy(conn, p, sigma)
    left, right = eye_centres(p, a)
    p = symmetrize(p * (INTEROCULAR_CM / np.linalg.norm(left - right)), sigma)
    p -= p.mean(axis=0) * np.array([0.0, 1.0, 1.0])
    return p, sigma, a


def _neutral_residuals(v: np.ndarray, a: Anatomy) -> np.ndarray:
    gap = v[a.upper_lip_inner, 1] - v[a.lower_lip_inner, 1] - LIP_CONTACT_CM
    gap_z = v[a.upper_lip_inner, 2] - v[a.lower_lip_inner, 2]
    stomion = v[[an.STOMION_UP, an.STOMION_DOWN], 1].mean()
    corners = v[[an.MOUTH_CORNER_L, an.MOUTH_CORNER_R], 1] - (stomion - CORNER_DROP_CM)
    width = v[an.MOUTH_CORNER_L, 0] - v[an.MOUTH_CORNER_R, 0] - MOUTH_WIDTH_IOD * INTEROCULAR_CM
    eye = a.left
    aperture = (v[eye.upper_lid, 1].max() - v[eye.lower_lid, 1].min()) / np.linalg.norm(
        v[eye.eye_outer] - v[eye.eye_inner]) - EYE_APERTURE_RATIO
    return np.concatenate([gap, 0.3 * gap_z, 2.0 * corners, [width, 3.0 * aperture]])


def neutralize(shape: np.ndarray, shapes: dict[str, np.ndarray], a: Anatomy) -> tuple[np.ndarray, dict[str, float]]:
    """Close the lips and relax the mouth corners with the authored shapes (symmetric pairs summed):
    linear least squares on lip contact and corner height, lightly regularized."""
    basis = [shapes[n] if n in shapes else shapes[n + "_L"] + shapes[n + "_R"] for n in NEUTRALIZERS]
    r0 = _neutral_residuals(shape, a)
    jac = np.column_stack([_neutral_residuals(shape + b, a) - r0 for b in basis])
    lam = 0.01
    w = np.linalg.solve(jac.T @ jac + lam * np.eye(len(basis)), -jac.T @ r0)
    out = shape + np.tensordot(w, np.stack(basis), axes=1)
    return out, dict(zip(NEUTRALIZERS, map(float, w), strict=True))


def vertex_correspondence(triangles: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Landmark i is vertex i: one triangle holding it and a one-hot barycentric weight."""
    tri_of = np.full(n, -1, dtype=np.int32)
    corner_of = np.zeros(n, dtype=np.int32)
    for t, face in enumerate(triangles):
        for c, vi in enumerate(face):
            if tri_of[vi] < 0:
                tri_of[vi], corner_of[vi] = t, c
    bary = np.zeros((n, 3), dtype=np.float32)
    bary[np.arange(n), corner_of] = 1.0
    return tri_of, bary


def generate(raw_landmarks: np.ndarray, conn: Connections) -> FaceModel:
    """Build the builtin FaceModel from (468, 3) astronaut landmarks (image space) and the edge lists."""
    shape, sigma, a = canonical_shape(landmarks_to_model(raw_landmarks), conn)
    triangles = triangulate_edges(conn.edges["FACEMESH_TESSELATION"], shape)
    first = ExpressionAuthor(shape, triangles, a, sigma).all_shapes()
    neutral, neutral_weights = neutralize(shape, first, a)
    return model_on_neutral(symmetrize(neutral, sigma), triangles, a, sigma, conn, neutral_weights)


def model_on_neutral(neutral: np.ndarray, triangles: np.ndarray, a: Anatomy, sigma: np.ndarray, conn: Connections,
                     neutral_weights: dict[str, float]) -> FaceModel:
    """generate's second half: the modes, UVs and correspondences authored on the (468, 3) cm neutral.
    Its own entry point because the authoring's region radii are sharp: the landmark model's output
    drifts by up to ~1e-3 cm between CPUs, enough to move a vertex across a radius, so the committed
    pack is checked by re-authoring its modes on its own neutral (tests/unit/facemodel)."""
    shapes = ExpressionAuthor(neutral, triangles, a, sigma).all_shapes()
    ids, id_names = identity_modes(neutral, a, sigma)
    tri_of, bary = vertex_correspondence(triangles, len(neutral))
    regions = {k: v.tolist() for k, v in landmark_regions(neutral, a).items()}
    contours = {name: conn.vertices(key).tolist() for name, key in CONTOURS.items()}
    return FaceModel(
        neutral=neutral.astype(np.float32),
        identity_modes=ids.astype(np.float32),
        expression_modes=np.stack([shapes[n] for n in NAMES]).astype(np.float32),
        expression_names=NAMES,
        triangles=triangles,
        uv=face_uv(neutral, triangles),
        triangle_uv=triangles.copy(),
        landmark_triangles=tri_of,
        landmark_barycentric=bary,
        meta={
            "name": "builtin",
            "units": "cm",
            "frame": "model: +X subject's left, +Y up, +Z to viewer",
            "source": "MediaPipe face-mesh topology (Apache-2.0 edge lists); shape from the face-landmark "
            "model on skimage.data.astronaut() (public domain); modes authored by magicmirror",
            "license": "MIT (magicmirror); topology Apache-2.0 (MediaPipe)",
            "identity_names": id_names,
            "mirror_pairing": sigma.tolist(),
            "neutralization_weights": neutral_weights,
            "regions": regions,
            "landmark_regions": regions,
            "contours": contours,
            "interocular_cm": INTEROCULAR_CM,
        },
    )


def load_connections_cached(model_dir: Path) -> Connections:
    """The published edge lists from the model-file cache in model_dir (`magicmirror models fetch`)."""
    from magicmirror.assets import model_path
    from magicmirror.facemodel.topology import load_connections

    return load_connections(model_path("face_mesh_connections.py", model_dir))


def main(argv: list[str], model_dir: Path) -> int:
    from magicmirror.facemodel.astronaut import astronaut_landmarks
    from magicmirror.facemodel.pack import save_pack

    out = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "data" / "builtin_pack.npz"
    model = generate(astronaut_landmarks(model_dir), load_connections_cached(model_dir))
    save_pack(model, out)
    print(f"wrote {out}: {model.n_vertices} vertices, {len(model.triangles)} triangles, "
          f"{len(model.identity_modes)} identity modes, {len(model.expression_names)} expressions")
    return 0

