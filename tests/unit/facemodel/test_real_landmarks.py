"""Both packs explain real MediaPipe landmarks: per photo, a similarity + 40 identity modes fitted to
the 468 landmarks of the multi-view fixtures (../shared; skipped when absent) leave a small residual.
`-s` prints the figures quoted in magicmirror/facemodel/README.md."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.facemodel import load_face_model
from magicmirror.facemodel.registration import similarity
from magicmirror.settings import get_settings

SETS = ("facegeo_S1_lab", "facegeo_S3_man_phone", "hrn_armie_hammer", "photomaker_scarlett")


@pytest.fixture(scope="module")
def landmark_sets(faces_dir):
    from magicmirror.media.images import read_image
    from magicmirror.perception import create_landmarker

    landmarker = create_landmarker(get_settings().model_dir)
    out = {}
    for name in SETS:
        views = []
        for path in sorted((faces_dir / "multiview" / name).iterdir()):
            if path.suffix.lower() in (".png", ".jpg"):
                faces = landmarker.detect(read_image(path))
                if faces:
                    views.append(faces[0].landmarks.astype(np.float64) * np.array([1.0, -1.0, -1.0]))
        out[name] = views
    return out


def fit_residual(model, landmarks: np.ndarray, k: int, reg: float = 1.0) -> float:
    """Mean 2D distance after fitting s, R, t and k identity coefficients to (468, 3) landmarks
    (axes flipped to the model frame), in units of the landmarks' inter-ocular distance."""
    mean = model.landmark_vertices(model.neutral).astype(np.float64)
    modes = model.landmark_vertices(model.identity_modes[:k]).astype(np.float64).reshape(k, 468 * 3).T
    c = np.zeros(k)
    for _ in range(15):
        shape = (mean.ravel() + modes @ c).reshape(468, 3)
        s, r, t = similarity(shape, landmarks)
        back = ((landmarks - t) @ r) / s
        if k:
            c = np.linalg.solve(modes.T @ modes + reg * np.eye(k), modes.T @ (back - mean).ravel())
    shape = (mean.ravel() + modes @ c).reshape(468, 3)
    s, r, t = similarity(shape, landmarks)
    fitted = s * shape @ r.T + t
    iod = np.linalg.norm(landmarks[[33, 133]].mean(0) - landmarks[[263, 362]].mean(0))
    return float(np.linalg.norm((fitted - landmarks)[:, :2], axis=1).mean() / iod)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["builtin", "ict"])
def test_pack_explains_real_landmarks(landmark_sets, name):
    if name == "ict":
        if not get_settings().ict_files().source.is_file():
            pytest.skip("ICT-FaceKit Light source absent")
    model = load_face_model(name, get_settings().ict_files())
    for set_name, views in landmark_sets.items():
        assert views, f"no face found in {set_name}"
        neutral = np.mean([fit_residual(model, v, 0) for v in views])
        fitted = np.mean([fit_residual(model, v, 40) for v in views])
        print(f"{name} {set_name}: residual/IOD neutral {neutral:.4f}, 40 identity modes {fitted:.4f}")
        assert fitted < 0.045 and fitted < 0.85 * neutral
