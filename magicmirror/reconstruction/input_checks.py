"""Checks on a photo set before and during static modeling; messages name the photo and the reason."""

from __future__ import annotations

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.reconstruction.displacement import sample_bilinear

MIN_PHOTOS, MAX_PHOTOS = 2, 12
# A photo whose longer side differs from the set's median by more than this factor is refused;
# beyond SIZE_WARN it is only reported (the focal length is shared as a fraction of the longer side,
# which holds for one camera, and detail differs a lot between the views).
SIZE_REFUSE, SIZE_WARN = 3.0, 1.5


def check_photo_count(names: list[str]) -> None:
    if not MIN_PHOTOS <= len(names) <= MAX_PHOTOS:
        raise InputError(f"static modeling needs {MIN_PHOTOS} to {MAX_PHOTOS} photos of one person; "
                         f"got {len(names)}")


def check_sizes(sizes: list[tuple[int, int]], names: list[str]) -> list[str]:
    """(width, height) per photo -> warnings; InputError for a photo of very different size."""
    longer = np.array([max(s) for s in sizes], np.float64)
    median = float(np.median(longer))
    warnings = []
    for name, side, (w, h) in zip(names, longer, sizes, strict=True):
        ratio = max(side / median, median / side)
        if ratio > SIZE_REFUSE:
            raise InputError(f"{name}: {w}×{h} px differs from the other photos (median longer side "
                             f"{median:.0f} px) by {ratio:.1f}×; use photos from one camera")
        if ratio > SIZE_WARN:
            warnings.append(f"{name}: {w}×{h} px differs from the other photos' size by {ratio:.1f}×")
    return warnings


def view_axes(cameras: list[ViewCamera]) -> np.ndarray:
    """(views, 3) unit optical axes in the model frame."""
    return np.stack([c.R.T @ np.array([0.0, 0.0, 1.0]) for c in cameras])


def check_parallax(cameras: list[ViewCamera], names: list[str], min_deg: float) -> str | None:
    """A warning when all views see the face from nearly the same direction (no parallax), else None."""
    axes = view_axes(cameras)
    cos = np.clip(axes @ axes.T, -1.0, 1.0)
    spread = float(np.degrees(np.arccos(cos.min())))
    if spread < min_deg:
        return (f"all photos ({', '.join(names)}) show the face from nearly the same angle (largest "
                f"difference {spread:.1f}° < {min_deg:.0f}°): no parallax to refine the shape, so the "
                "avatar is the coarse fit; add photos turned left and right")
    return None


def skin_chroma(images: list[np.ndarray], cameras: list[ViewCamera], vertices: np.ndarray,
                visible: np.ndarray) -> np.ndarray:
    """(views, 2) median CIELAB (a*, b*) of the face at the fitted mesh's visible vertices."""
    out = []
    for image, camera, seen in zip(images, cameras, visible, strict=True):
        lab = cv2.cvtColor(image, cv2.COLOR_RGB2LAB).astype(np.float32)
        uv = camera.project(vertices[seen])[0]
        ab = np.stack([sample_bilinear(lab[..., c], uv, cv2.BORDER_REPLICATE) for c in (1, 2)], axis=1)
        out.append(np.median(ab, axis=0) - 128.0 if len(ab) else np.zeros(2))
    return np.array(out)


def check_same_person(chroma: np.ndarray, names: list[str], max_deviation: float) -> None:
    """InputError naming the photo whose face colour departs from the others' (another person).

    Landmark geometry does not tell people apart here (measured on the fixtures: with either pack,
    a stranger's view fits the shared identity as well as the subject's own views), so the check
    uses skin chroma, which photos of one person share and lighting changes little: a view whose
    median (a*, b*) lies more than max_deviation from the median of the other views is refused.
    Measured: same person ≤ 3.1 (one session) and ≤ 8.3 (photos from different sources); a
    different person 9.5–18. It misses look-alikes in skin tone; a face-recognition model would not."""
    if len(chroma) < 3:
        return  # with two photos there is no majority to say which one is the odd one
    dev = np.array([np.linalg.norm(chroma[j] - np.median(np.delete(chroma, j, axis=0), axis=0))
                    for j in range(len(chroma))])
    worst = int(np.argmax(dev))
    if dev[worst] > max_deviation:
        raise InputError(f"{names[worst]}: the face does not match the other photos (skin colour differs "
                         f"by {dev[worst]:.1f} CIELAB units, more than {max_deviation:.0f}): the photos must "
                         "show one person")
