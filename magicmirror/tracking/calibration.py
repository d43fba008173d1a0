"""A blendshape model from a face-model pack, with identity coefficients fitted to video frames.

For a video whose subject has no avatar (no photos), b0 = neutral + identity·modes is fitted to
the landmarks of some of its frames, alternating with tracking those frames: frames in any
expression can be used because the expression weights are fitted at the same time.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from magicmirror.facemodel.blendshapes import BlendshapeModel
from magicmirror.facemodel.pack import FaceModel
from magicmirror.tracking.landmark_sets import interocular
from magicmirror.tracking.pose import projection_jacobian
from magicmirror.tracking.tracker import Tracker, TrackerSettings

SIDE_SOFTNESS_CM = 0.6  # a sided shape's reach across the midline, as the builtin pack authors its shapes


def blendshapes_from_face_model(face: FaceModel, identity: np.ndarray | None = None,
                                rest: np.ndarray | None = None, smile_lip_lift: float = 0.0) -> BlendshapeModel:
    """b0 = neutral (+ identity (k_id,) · identity modes) (+ rest (k_exp,) · expression modes),
    deltas = the pack's expression modes (the smiles widened by smile_lip_lift, smile_with_lip_lift).

    The expression modes are used as they are (not transferred onto the new identity): a fair
    approximation for identity coefficients of order 1. rest: the subject's resting expression
    (fit_rest_expression), so that weights measure departures from it."""
    b0 = face.shape(identity=identity, expression=rest)
    deltas = face.expression_modes.astype(np.float32)
    if smile_lip_lift:
        deltas = smile_with_lip_lift(deltas, face.expression_names, face.neutral[:, 0], smile_lip_lift)
    return BlendshapeModel(
        b0=b0, deltas=deltas, names=tuple(face.expression_names),
        triangles=face.triangles.astype(np.int32), landmark_triangles=face.landmark_triangles.astype(np.int32),
        landmark_barycentric=face.landmark_barycentric.astype(np.float32),
        albedo=np.ones(face.n_vertices, np.float32), face_model=face.name)


def smile_with_lip_lift(deltas: np.ndarray, names: tuple[str, ...] | list[str], x: np.ndarray, share: float
                        ) -> np.ndarray:
    """(k, n, 3) expression deltas -> a copy whose mouthSmile_L/_R also lift the upper lip by `share`
    of mouthShrugUpper on their side; x (n,) the neutral's vertex x, cm (+X the subject's left).

    The builtin pack's smile moves only the corners (7.5 mm up, 5.5 mm out) and leaves the lip
    centres still; in people the upper lip rises with them, and the fit took that lift from
    mouthShrugUpper (3.5 mm at weight 1), which it drove to 1 beside a full smile (asked unbounded:
    1.57 on liveportrait/d9, 1.44 on d13). Unchanged without all three shapes."""
    index = {n: i for i, n in enumerate(names)}
    if not {"mouthSmile_L", "mouthSmile_R", "mouthShrugUpper"} <= index.keys():
        return deltas
    out = np.array(deltas, copy=True)
    shrug = deltas[index["mouthShrugUpper"]]
    for name, side in (("mouthSmile_L", 1.0), ("mouthSmile_R", -1.0)):
        on_side = 0.5 * (1.0 + np.tanh(side * np.asarray(x, np.float64) / SIDE_SOFTNESS_CM))
        out[index[name]] += (share * on_side[:, None] * shrug).astype(out.dtype)
    return out


def fit_identity(face: FaceModel, frames: list[np.ndarray], K: np.ndarray, rounds: int = 3,
                 ridge: float = 0.3, settings: TrackerSettings | None = None,
                 smile_lip_lift: float = 0.0) -> np.ndarray:
    """Identity coefficients (k_id,) float64 that fit the landmark frames best.

    frames: (468, 3) landmark arrays (px, MediaPipe convention) of one person, in time order;
    K (3, 3). Each round tracks the frames with the current b0, then takes one Gauss-Newton step
    on the identity with pose and weights fixed; ridge·‖β‖² keeps β near the modes' N(0, 1) prior
    (in the tracker's %IOD units, per frame)."""
    # the frames are a sparse sample, not consecutive: temporal smoothing would couple them
    settings = replace(settings or TrackerSettings(), mu_sm=0.0)
    beta = np.zeros(face.identity_modes.shape[0])
    id_lm = face.landmark_vertices(face.identity_modes.astype(np.float64))                  # (k_id, L, 3)
    for _ in range(rounds):
        model = blendshapes_from_face_model(face, beta, smile_lip_lift=smile_lip_lift)
        tracker = Tracker(model, settings)
        state = tracker.new_state()
        H = ridge * len(frames) * np.eye(len(beta))
        g = ridge * len(frames) * beta
        for lm in frames:
            result, state = tracker.track(state, lm, None, K)
            if result.lost:
                continue
            u = np.asarray(lm, np.float64)[:, :2]
            scale = 100.0 / float(interocular(u))
            cam = tracker.landmark_points(result.weights) @ result.R.T + result.t
            r = (result.landmarks_2d - u) * scale                                            # (L, 2)
            M = projection_jacobian(cam, K) @ result.R                                      # (L, 2, 3)
            J = np.einsum("lac,klc->lak", M, id_lm).reshape(-1, len(beta)) * scale          # (2L, k_id)
            Jc = J * np.repeat(tracker.c, 2)[:, None]
            H += Jc.T @ J
            g += Jc.T @ r.reshape(-1)
        beta = beta - np.linalg.solve(H, g)
    return beta


def fit_rest_expression(face: FaceModel, frames: list[np.ndarray], K: np.ndarray, identity: np.ndarray | None,
                        quantile: float = 0.2, settings: TrackerSettings | None = None,
                        rounds: int = 1, smile_lip_lift: float = 0.0) -> np.ndarray:
    """(k_exp,) float64 expression weights of the subject's resting face: per shape, the `quantile`
    of its weights over the landmark frames (tracked with b0 = neutral + identity); each further
    round tracks again with the rest so far in b0 and adds what is left (the lasso shrinks each
    round's estimate, so one round leaves part of the rest to show as weights).

    A shape that is on in most frames belongs to the face, not to an expression: the builtin pack's
    neutral has higher brows and narrower eyes than many people, which the fit otherwise explains
    with browDown and eyeWide on every frame, and a blink then shows as eyeWide falling instead of
    eyeBlink rising."""
    settings = replace(settings or TrackerSettings(), mu_sm=0.0)
    rest = np.zeros(len(face.expression_names))
    for _ in range(rounds):
        tracker = Tracker(blendshapes_from_face_model(face, identity, rest, smile_lip_lift), settings)
        state, weights = tracker.new_state(), []
        for lm in frames:
            result, state = tracker.track(state, lm, None, K)
            if not result.lost:
                weights.append(result.weights)
        if not weights:
            break
        rest = rest + np.quantile(np.array(weights), quantile, axis=0)
    return rest
