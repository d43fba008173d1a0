"""The head's inner parts: eyeballs (sclera, iris, pupil; eyeLook* rotate them), upper and lower
teeth, and a tongue (tongueOut pushes it out). Each follows the face through a few face vertices
(the eye opening; the upper lip; the lower lip and chin). Model frame, cm; textures (h, w, 3)
uint8 RGB, row 0 at v = 1 (formats.glb).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# Gaze: degrees the eyeball turns at weight 1 (ARKit's eyeLook* ranges, roughly a comfortable gaze).
LOOK_OUT_DEG, LOOK_IN_DEG, LOOK_UP_DEG, LOOK_DOWN_DEG = 30.0, 26.0, 22.0, 26.0
IRIS_DIAMETER_CM = 1.17  # adult average, on a 1.2 cm eyeball radius
PUPIL_FRACTION = 0.4     # pupil diameter over iris diameter
EYE_TEXTURE = 128
SCLERA = np.array([236.0, 230.0, 224.0])
TEETH = np.array([218.0, 210.0, 192.0])  # ivory in the mouth's shade: white teeth glare through parted lips
TEETH_GAP = 0.2  # biting edge to the lips' mean height, in the head's scale s
GUM = np.array([190.0, 100.0, 105.0])
TONGUE = np.array([196.0, 92.0, 98.0])


@dataclass
class HeadPart:
    """One mesh of the head: vertices (n, 3) cm; triangles (f, 3) counter-clockwise from outside;
    uv (f, 3, 2) per-corner texture coordinates (v up) into the part's own texture, or None for the
    head, whose face corners use the face texture (see `atlas_uv`); follow_index / follow_weight
    (n, K): vertex i moves by sum_k w_ik * (displacement of face vertex j_ik); targets: extra morph
    targets {ARKit name: (n, 3) cm offsets} on top of the followed face blendshapes."""

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray | None
    follow_index: np.ndarray
    follow_weight: np.ndarray
    targets: dict[str, np.ndarray] = field(default_factory=dict)
    texture: np.ndarray | None = None
    min_target_cm: float = 1e-4

    def follow(self, face_displacement: np.ndarray) -> np.ndarray:
        """(..., n_face, 3) face displacements -> (..., n, 3) this part's displacements."""
        picked = face_displacement[..., self.follow_index, :]  # (..., n, K, 3)
        return np.einsum("...nkd,nk->...nd", picked, self.follow_weight)


def _rotation(axis: str, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _uv_sphere(n_theta: int, n_phi: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit sphere with its poles on +Z (front) and -Z: points (n, 3), triangles (f, 3) outward,
    and each vertex's (theta, phi)."""
    theta = np.linspace(0, np.pi, n_theta + 1)[1:-1]
    phi = np.arange(n_phi) * 2 * np.pi / n_phi
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    pts = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], axis=-1).reshape(-1, 3)
    angles = np.stack([tt.ravel(), pp.ravel()], axis=1)
    front, back = len(pts), len(pts) + 1
    pts = np.concatenate([pts, [[0, 0, 1.0], [0, 0, -1.0]]])
    angles = np.concatenate([angles, [[0.0, 0.0], [np.pi, 0.0]]])
    tris = []
    for i in range(n_theta - 1):
        for j in range(n_phi):
            a, b = i * n_phi + j, i * n_phi + (j + 1) % n_phi
            if i == 0:
                tris.append([front, a, b])
            if i == n_theta - 2:
                tris.append([a, back, b])
            else:
                c, d = a + n_phi, b + n_phi
                tris += [[a, c, d], [a, d, b]]
    return pts, np.asarray(tris, np.int64), angles


def eye_texture(iris_rgb, size: int = EYE_TEXTURE) -> np.ndarray:
    """(size, size, 3) uint8: the eyeball in polar coordinates (centre: the gaze direction, radius:
    the angle from it over pi): pupil, iris with a dark limbal ring, sclera."""
    yy, xx = np.mgrid[0:size, 0:size] + 0.5
    rho = np.hypot(xx - size / 2, yy - size / 2) / (size / 2)
    angle = np.arctan2(yy - size / 2, xx - size / 2)
    iris_rho = np.arcsin(IRIS_DIAMETER_CM / 2 / 1.2) / np.pi
    iris = np.asarray(iris_rgb, np.float64) * (0.85 + 0.15 * np.cos(angle * 23.0))[..., None]
    iris *= np.clip(1.2 - 0.6 * rho / iris_rho, 0.6, 1.1)[..., None]
    out = np.where((rho < iris_rho)[..., None], iris, SCLERA * np.clip(1.05 - 0.25 * rho, 0.7, 1.0)[..., None])
    out = np.where((np.abs(rho - iris_rho) < 0.012)[..., None], iris * 0.45, out)
    out = np.where((rho < iris_rho * PUPIL_FRACTION)[..., None], np.array([14.0, 11.0, 11.0]), out)
    return np.clip(out, 0, 255).astype(np.uint8)


def _eye_corner_uv(angles: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(f, 3, 2) polar texture coordinates; a back-pole corner takes its triangle's mean azimuth
    (it lies on the sclera, whose colour does not depend on it)."""
    theta, phi = angles[tris, 0], angles[tris, 1].copy()
    pole = theta >= np.pi - 1e-9
    other = np.where(pole, 0.0, phi).sum(axis=1) / 2.0
    phi = np.where(pole, other[:, None], phi)
    rho = theta / np.pi
    return np.stack([0.5 + 0.5 * rho * np.cos(phi), 0.5 + 0.5 * rho * np.sin(phi)], axis=-1)


def gaze_targets(offsets: np.ndarray, side: int) -> dict[str, np.ndarray]:
    """{eyeLook*_L or _R: (n, 3) cm} the moves of an eyeball's vertices, given as offsets (n, 3) from
    its centre of rotation, turning by the eyeLook* angles; side +1 for the subject's left eye."""
    suffix = "_L" if side > 0 else "_R"
    turns = {"eyeLookOut": _rotation("y", side * LOOK_OUT_DEG), "eyeLookIn": _rotation("y", -side * LOOK_IN_DEG),
             "eyeLookUp": _rotation("x", -LOOK_UP_DEG), "eyeLookDown": _rotation("x", LOOK_DOWN_DEG)}
    return {key + suffix: offsets @ rot.T - offsets for key, rot in turns.items()}


def polar_eye_uv(offsets: np.ndarray, triangles: np.ndarray, radius: float) -> np.ndarray:
    """(f, 3, 2) eye_texture coordinates of any eyeball mesh looking along +Z: offsets (n, 3) cm
    from its centre, radius its radius; the angle from the gaze is scaled so that the iris keeps
    IRIS_DIAMETER_CM across. Triangles near the back pole (whose corners' azimuths spread around
    it) take one sclera texel."""
    unit = offsets / np.maximum(np.linalg.norm(offsets, axis=1, keepdims=True), 1e-12)
    theta = np.arccos(np.clip(unit[:, 2], -1.0, 1.0))
    phi = np.arctan2(unit[:, 1], unit[:, 0])
    iris_here = np.arcsin(min(IRIS_DIAMETER_CM / 2 / radius, 1.0))
    rho = np.clip(theta / np.pi * np.arcsin(IRIS_DIAMETER_CM / 2 / 1.2) / iris_here, 0.0, 0.95)
    uv = np.stack([0.5 + 0.5 * rho * np.cos(phi), 0.5 + 0.5 * rho * np.sin(phi)], axis=-1)[triangles]
    back = (theta[triangles] > 0.9 * np.pi).any(axis=1)
    uv[back] = (0.5 + 0.5 * 0.95, 0.5)
    return uv


def eye_part(name: str, centre: np.ndarray, radius: float, corners: np.ndarray, side: int, iris_rgb) -> HeadPart:
    """An eyeball at centre (3,) cm looking along +Z that follows its eye opening's two corner
    vertices `corners` (2,) (blinks and squints barely move them); side +1 for the subject's left
    eye (+X), -1 for the right."""
    unit, tris, angles = _uv_sphere(16, 32)
    vertices = centre + radius * unit
    targets = gaze_targets(radius * unit, side)
    index = np.broadcast_to(np.asarray(corners, np.int64), (len(vertices), 2)).copy()
    weight = np.full(index.shape, 0.5)
    return HeadPart(name, vertices, tris, _eye_corner_uv(angles, tris), index, weight, targets,
                    eye_texture(iris_rgb))


def _arch(centre: np.ndarray, axes: np.ndarray, y_edge: float, height: float, s: float, n: int = 28):
    """A closed band of teeth along the cavity's front arch: vertices, triangles (outward), corner uv
    (u along the arch, v from the biting edge 1 to the gum 0)."""
    phi = np.linspace(-np.radians(72), np.radians(72), n)
    thickness = 0.55 * s
    rows = []
    for radial, y in ((0.8, y_edge), (0.8, y_edge + height), (0.8 - thickness / axes[2], y_edge + height),
                      (0.8 - thickness / axes[2], y_edge)):
        rows.append(np.stack([centre[0] + radial * axes[0] * np.sin(phi), np.full(n, y),
                              centre[2] + radial * axes[2] * np.cos(phi)], axis=1))
    vertices = np.concatenate(rows)
    gum_v = [1.0, 0.0, 0.0, 1.0]
    tris, uvs = [], []
    for r in range(4):
        r2 = (r + 1) % 4
        for i in range(n - 1):
            a, b, c, d = r * n + i, r * n + i + 1, r2 * n + i + 1, r2 * n + i
            u0, u1 = i / (n - 1), (i + 1) / (n - 1)
            tris += [[a, b, c], [a, c, d]]
            uvs += [
                [(u0, gum_v[r]), (u1, gum_v[r]), (u1, gum_v[r2])],
                [(u0, gum_v[r]), (u1, gum_v[r2]), (u0, gum_v[r2])],
            ]
    for i in (0, n - 1):  # end caps
        cap = [r * n + i for r in range(4)]
        tris += [[cap[0], cap[1], cap[2]], [cap[0], cap[2], cap[3]]]
        uvs += [[(0.0, 0.5)] * 3] * 2
    tris, uvs = np.asarray(tris, np.int64), np.asarray(uvs, np.float64)
    # Outward: the band's first face (front, biting edge to gum) must face +Z at the midline.
    p = vertices[tris[(n // 2) * 2]]
    if np.cross(p[1] - p[0], p[2] - p[0])[2] < 0:
        tris, uvs = tris[:, ::-1].copy(), uvs[:, ::-1].copy()
    return vertices, tris, uvs


def teeth_texture(width: int = 256, height: int = 32, n_teeth: int = 14) -> np.ndarray:
    """(height, width, 3) uint8: teeth along u with thin gaps, a gum band at v = 0 (bottom rows)."""
    u = (np.arange(width) + 0.5) / width
    v = 1.0 - (np.arange(height) + 0.5) / height
    frac = (u * n_teeth) % 1.0
    gap = np.minimum(frac, 1 - frac) < 0.06
    col = np.where(gap[None, :, None], TEETH * 0.55, TEETH * (0.9 + 0.1 * np.sin(np.pi * frac))[None, :, None])
    col = np.broadcast_to(col, (height, width, 3)).copy()
    col[v < 0.18] = GUM
    return np.clip(col, 0, 255).astype(np.uint8)


def _lip_sets(face_v: np.ndarray, loop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y0 = face_v[loop, 1].mean()
    upper = loop[face_v[loop, 1] >= y0]
    lower = loop[face_v[loop, 1] < y0]
    return upper, lower


def _follow_rows(n: int, sets: list[tuple[np.ndarray, float]]) -> tuple[np.ndarray, np.ndarray]:
    """(n, K) indices and weights: each set of face vertices shares its weight equally."""
    idx = np.concatenate([s for s, _ in sets])
    w = np.concatenate([np.full(len(s), total / len(s)) for s, total in sets])
    return np.broadcast_to(idx, (n, len(idx))).copy(), np.broadcast_to(w, (n, len(w))).copy()


def teeth_part(face_v: np.ndarray, loop: np.ndarray, centre: np.ndarray, axes: np.ndarray, s: float,
               chin: int) -> HeadPart:
    """Upper teeth (following the upper lip) and lower teeth (the lower lip and the chin vertex:
    the jaw)."""
    stomion = face_v[loop, 1].mean()
    # The biting edges sit TEETH_GAP above and below the lips' line, so a mouth parted at rest shows
    # the dark cavity (a soft, closed-looking mouth), and the teeth show once the jaw or lips open.
    upper_v, upper_t, upper_uv = _arch(centre, axes, stomion + TEETH_GAP * s, 0.95 * s, s)
    lower_v, lower_t, lower_uv = _arch(centre - np.array([0, 0, 0.1 * s]), axes * 0.96,
                                       stomion - TEETH_GAP * s, -0.85 * s, s)
    lower_t = lower_t[:, ::-1] + len(upper_v)
    lower_uv = lower_uv[:, ::-1]
    vertices = np.concatenate([upper_v, lower_v])
    upper, lower = _lip_sets(face_v, loop)
    up_i, up_w = _follow_rows(len(upper_v), [(upper, 1.0)])
    lo_i, lo_w = _follow_rows(len(lower_v), [(lower, 0.5), (np.array([chin]), 0.5)])
    width = max(up_i.shape[1], lo_i.shape[1])
    index = np.zeros((len(vertices), width), np.int64)
    weight = np.zeros((len(vertices), width))
    index[:len(upper_v), :up_i.shape[1]], weight[:len(upper_v), :up_i.shape[1]] = up_i, up_w
    index[len(upper_v):, :lo_i.shape[1]], weight[len(upper_v):, :lo_i.shape[1]] = lo_i, lo_w
    return HeadPart("teeth", vertices, np.concatenate([upper_t, lower_t]), np.concatenate([upper_uv, lower_uv]),
                    index, weight, {}, teeth_texture())


def tongue_part(face_v: np.ndarray, loop: np.ndarray, centre: np.ndarray, axes: np.ndarray, s: float,
                chin: int) -> HeadPart:
    """A flattened ellipsoid on the cavity's floor following the jaw; tongueOut pushes its tip
    2 cm forward (the front moves most, the root not at all)."""
    unit, tris, _ = _uv_sphere(10, 20)
    stomion = face_v[loop, 1].mean()
    semi = np.array([min(1.8 * s, 0.72 * axes[0]), 0.5 * s, 1.7 * s])
    c = np.array([centre[0], stomion - 0.95 * s, centre[2] + 0.15 * s])
    vertices = c + unit * semi
    front = np.clip((vertices[:, 2] - (c[2] - semi[2])) / (2 * semi[2]), 0.0, 1.0) ** 2
    targets = {"tongueOut": front[:, None] * np.array([0.0, 0.25 * s, 2.0 * s])}
    _, lower = _lip_sets(face_v, loop)
    index, weight = _follow_rows(len(vertices), [(lower, 0.5), (np.array([chin]), 0.5)])
    uv = np.full((len(tris), 3, 2), 0.5)
    texture = np.broadcast_to(TONGUE.astype(np.uint8), (4, 4, 3)).copy()
    return HeadPart("tongue", vertices, tris, uv, index, weight, targets, texture)
