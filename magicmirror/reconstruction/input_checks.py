"""Checks on a photo set before and during static modeling; messages name the photo and the reason."""

from __future__ import annotations

import numpy as np

from magicmirror.errors import InputError
from magicmirror.reconstruction.camera import ViewCamera

MIN_PHOTOS, MAX_PHOTOS = 2, 12
# A photo whose longer side differs from the set's median by more than this factor is refused;
# beyond SIZE_WARN it is only reported (the focal length is shared as a fraction of the longer side,
# which holds for one camera, and detail differs a lot between the views).
SIZE_REFUSE, SIZE_WARN = 4.0, 1.5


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


def check_same_person(view_error: np.ndarray, own_error: np.ndarray, names: list[str],
                      max_error: float, max_ratio: float) -> None:
    """InputError naming the photo whose face the shared identity does not explain.

    view_error: (views,) landmark error / IOD with the identity shared by all views; own_error: with
    the identity fitted to that view alone. A different person fits the shared face much worse than
    its own face; the same person fits both about equally."""
    ratio = view_error / np.maximum(own_error, 1e-6)
    worst = int(np.argmax(ratio))
    if view_error[worst] > max_error and ratio[worst] > max_ratio:
        raise InputError(f"{names[worst]}: the face does not match the other photos (landmark error "
                         f"{view_error[worst]:.3f} IOD with the shared face, {own_error[worst]:.3f} on its "
                         "own): the photos must show one person")
