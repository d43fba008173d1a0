"""The generated template head as a signed distance field, and rays cast onto it.

Cranium, jaw, neck (cut flat) and ears are ellipsoids and a cylinder joined by smooth unions, placed
relative to the face's own landmarks so that a face of any size gets a head in proportion. The
proportions are adult averages (head length glabella-opisthocranion 18.5 cm, breadth 15 cm,
menton-vertex 22.5 cm, neck radius 5.6 cm, ear 6 x 3.5 cm standing 1.8 cm off the skull), scaled by
the face's inter-ocular distance over 6.3 cm. Model frame, cm (docs/conventions.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REFERENCE_IOD_CM = 6.3
RAY_SAMPLES = 100


@dataclass(frozen=True)
class HeadShape:
    """Template head placement (model frame, cm): `centre` is the point the head surface is star-
    shaped from (rays start there); `neck_cut_y` the height of the flat cut under the neck; the rest
    are the parts' centres (3,) and semi-axes (3,)."""

    centre: np.ndarray
    cranium_centre: np.ndarray
    cranium_axes_up: np.ndarray
    cranium_axes_down: np.ndarray
    jaw_centre: np.ndarray
    jaw_axes: np.ndarray
    neck_centre_xz: np.ndarray
    neck_radii: np.ndarray
    neck_cut_y: float
    ear_centre: np.ndarray  # the left ear's; the right one is its mirror image
    ear_axes: np.ndarray
    ear_tilt_rad: float
    blend_cm: float

    @property
    def extent_cm(self) -> float:
        """A distance from `centre` beyond every part of the head."""
        return float(np.abs(self.cranium_axes_up).max() * 2.0 + abs(self.neck_cut_y - self.centre[1]) + 5.0)


def head_shape_for_face(glabella: np.ndarray, chin: np.ndarray, temple_l: np.ndarray, iod_cm: float) -> HeadShape:
    """The template head for a face given three of its landmarks (3,) cm (glabella, chin, the
    subject's left temple) and its inter-ocular distance; everything scales with iod_cm / 6.3."""
    s = float(iod_cm) / REFERENCE_IOD_CM
    back_z = glabella[2] - 18.5 * s
    top_y = chin[1] + 22.5 * s
    cranium_centre = np.array([0.0, glabella[1] + 0.2 * s, 0.5 * (glabella[2] + 0.3 * s + back_z)])
    cranium_up = np.array([7.5 * s, top_y - cranium_centre[1], 0.5 * (glabella[2] + 0.3 * s - back_z)])
    cranium_down = np.array([7.2 * s, 7.5 * s, cranium_up[2] * 0.92])
    jaw_centre = np.array([0.0, chin[1] + 4.2 * s, glabella[2] - 5.2 * s])
    jaw_axes = np.array([5.6 * s, 4.6 * s, 5.4 * s])
    neck_xz = np.array([0.0, glabella[2] - 8.6 * s])
    ear = np.array([abs(temple_l[0]) + 0.9 * s, glabella[1] - 2.6 * s, temple_l[2] - 2.3 * s])
    return HeadShape(
        centre=np.array([0.0, glabella[1] - 3.0 * s, glabella[2] - 8.0 * s]),
        cranium_centre=cranium_centre, cranium_axes_up=cranium_up, cranium_axes_down=cranium_down,
        jaw_centre=jaw_centre, jaw_axes=jaw_axes, neck_centre_xz=neck_xz,
        neck_radii=np.array([5.4 * s, 5.7 * s]), neck_cut_y=float(chin[1] - 7.5 * s),
        ear_centre=ear, ear_axes=np.array([1.0 * s, 3.0 * s, 1.75 * s]), ear_tilt_rad=np.radians(18.0),
        blend_cm=1.2 * s)


def _ellipsoid(p: np.ndarray, centre: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Approximate signed distance (cm) to an ellipsoid; exact on the surface's zero set."""
    q = (p - centre) / axes
    return (np.linalg.norm(q, axis=-1) - 1.0) * axes.min()


def _smooth_union(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth minimum: min(a, b) with a fillet of width k (cm)."""
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1 - h) + a * h - k * h * (1 - h)


def _cranium(p: np.ndarray, shape: HeadShape) -> np.ndarray:
    up = (p[..., 1:2] >= shape.cranium_centre[1])
    axes = np.where(up, shape.cranium_axes_up, shape.cranium_axes_down)
    q = (p - shape.cranium_centre) / axes
    return (np.linalg.norm(q, axis=-1) - 1.0) * axes.min(axis=-1)


def _neck(p: np.ndarray, shape: HeadShape) -> np.ndarray:
    d = np.stack([p[..., 0] - shape.neck_centre_xz[0], p[..., 2] - shape.neck_centre_xz[1]], axis=-1)
    radial = (np.linalg.norm(d / shape.neck_radii, axis=-1) - 1.0) * shape.neck_radii.min()
    top = shape.cranium_centre[1]
    return np.maximum(radial, np.maximum(shape.neck_cut_y - p[..., 1], p[..., 1] - top))


def _ear(p: np.ndarray, shape: HeadShape) -> np.ndarray:
    """Both ears (mirror images): tilted flattened ellipsoids standing off the skull's sides."""
    c, s = np.cos(shape.ear_tilt_rad), np.sin(shape.ear_tilt_rad)
    q = p.copy()
    q[..., 0] = np.abs(q[..., 0])
    q = q - shape.ear_centre
    rotated = np.stack([q[..., 0], c * q[..., 1] - s * q[..., 2], s * q[..., 1] + c * q[..., 2]], axis=-1)
    return _ellipsoid(rotated, np.zeros(3), shape.ear_axes)


def head_sdf(points: np.ndarray, shape: HeadShape) -> np.ndarray:
    """(..., 3) cm model frame -> (...,) signed distance to the template head (negative inside)."""
    p = np.asarray(points, np.float64)
    d = _smooth_union(_cranium(p, shape), _ellipsoid(p, shape.jaw_centre, shape.jaw_axes), shape.blend_cm * 2)
    d = _smooth_union(d, _neck(p, shape), shape.blend_cm * 2)
    return _smooth_union(d, _ear(p, shape), shape.blend_cm * 0.35)


def cast_rays(directions: np.ndarray, shape: HeadShape) -> np.ndarray:
    """(m, 3) unit directions from shape.centre -> (m,) distance (cm) to the head's outermost
    crossing along each ray (ears stand off the skull, so a ray may cross the surface more than once)."""
    directions = np.asarray(directions, np.float64)
    extent = shape.extent_cm
    radii = np.linspace(0.0, extent, RAY_SAMPLES)
    points = shape.centre + directions[:, None, :] * radii[None, :, None]
    inside = head_sdf(points, shape) < 0
    last = RAY_SAMPLES - 1 - np.argmax(inside[:, ::-1], axis=1)
    lo = radii[np.clip(last, 0, RAY_SAMPLES - 2)]
    hi = lo + radii[1]
    for _ in range(14):  # bisection on the bracket [lo inside, hi outside]
        mid = 0.5 * (lo + hi)
        outside = head_sdf(shape.centre + directions * mid[:, None], shape) >= 0
        hi = np.where(outside, mid, hi)
        lo = np.where(outside, lo, mid)
    return 0.5 * (lo + hi)
