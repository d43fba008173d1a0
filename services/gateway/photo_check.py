"""Per-photo checks for the capture guide: is there one face, and roughly which way it turns.

The head angles come from the 3D landmarks themselves (z is on the x scale, so the line between
the two tragions and the line from forehead to chin give yaw and pitch directly); they guide a
user taking photos, to a few degrees, and are not the pose the reconstruction solves for.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np

_lock = threading.RLock()  # check_photo holds it while the landmarker is created
_landmarker = None

TRAGION_R, TRAGION_L, FOREHEAD, CHIN = 234, 454, 10, 152


def _get_landmarker(model_dir: Path):
    global _landmarker
    with _lock:
        if _landmarker is None:
            from magicmirror.perception import create_landmarker

            _landmarker = create_landmarker(model_dir, threads=1)
        return _landmarker


def head_angles(landmarks: np.ndarray) -> tuple[float, float]:
    """(468, 3) landmarks (image px, z on the x scale, negative towards camera) -> (yaw, pitch) deg.

    yaw > 0: the face turns towards the subject's left (image right); pitch > 0: chin up.
    """
    across = landmarks[TRAGION_L] - landmarks[TRAGION_R]
    down = landmarks[CHIN] - landmarks[FOREHEAD]
    yaw = math.degrees(math.atan2(-across[2], across[0]))
    pitch = math.degrees(math.atan2(-down[2], down[1]))
    return yaw, pitch


def check_photo(image: np.ndarray, model_dir: Path) -> dict:
    """(h, w, 3) uint8 RGB -> {face_found, faces, yaw_deg, pitch_deg, message}."""
    with _lock:
        faces = _get_landmarker(model_dir).detect(image)
    if not faces:
        return {"face_found": False, "faces": 0, "yaw_deg": None, "pitch_deg": None,
                "message": "no face found: face the camera in good light, with the whole head in view"}
    face = max(faces, key=lambda f: f.area)
    yaw, pitch = head_angles(face.landmarks)
    if len(faces) > 1:
        message = f"{len(faces)} faces found: only one person should be in the photo"
    elif abs(yaw) > 50:
        message = f"turned {abs(yaw):.0f}° away: keep within about 45° of frontal"
    else:
        message = "ok"
    return {"face_found": True, "faces": len(faces), "yaw_deg": round(yaw, 1),
            "pitch_deg": round(pitch, 1), "message": message}
