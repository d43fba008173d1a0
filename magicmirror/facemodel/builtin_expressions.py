"""The builtin pack's 53 ARKit expression shapes, authored region by region on the 468-vertex mesh.

Each shape is a displacement field (468, 3) in cm, model frame, at weight 1. Handles (lid, lip,
brow, corner vertices) get an anatomically motivated displacement; vertices farther than a support
radius stay still; the rest follow the biharmonic interpolation (magicmirror.facemodel.deform).
The jaw is a rotation about a transverse axis near the temporomandibular joints, blended by a smooth
weight. Shapes are authored for the subject's left (+X) and mirrored exactly for the right.
"""

from __future__ import annotations

import numpy as np

from magicmirror.facemodel import anatomy as an
from magicmirror.facemodel.anatomy import Anatomy
from magicmirror.facemodel.arkit import NAMES, mirror
from magicmirror.facemodel.deform import Biharmonic
from magicmirror.facemodel.symmetry import mirror_field

JAW_OPEN_RAD = 0.27  # ~15 degrees: a wide but natural mouth opening at weight 1
JAW_CORNER_SHARE = 0.35


class ExpressionAuthor:
    """Authors displacement fields on one neutral shape.

    neutral: (468, 3) float64 cm, model frame, symmetric; triangles (f, 3); sigma: mirror pairing.
    """

    def __init__(self, neutral: np.ndarray, triangles: np.ndarray, anatomy: Anatomy, sigma: np.ndarray):
        self.v = np.asarray(neutral, dtype=np.float64)
        self.a = anatomy
        self.sigma = sigma
        self.bi = Biharmonic(self.v, triangles)
        self.n = len(self.v)

    # -- primitives -------------------------------------------------------------------------
    def field(self, handles: list[tuple[np.ndarray, np.ndarray]], radius: float,
              still: np.ndarray | None = None) -> np.ndarray:
        """Biharmonic field: handles [(indices, (k, 3) or (3,) displacement)], zero beyond `radius` cm
        of every handle vertex and on `still`."""
        values = np.zeros((self.n, 3))
        known = np.zeros(self.n, dtype=bool)
        idx_all = np.concatenate([np.atleast_1d(i) for i, _ in handles])
        dist = np.linalg.norm(self.v[:, None, :] - self.v[None, idx_all, :], axis=2).min(axis=1)
        known[dist > radius] = True
        if still is not None:
            known[still] = True
        for idx, disp in handles:
            values[idx] = disp
            known[idx] = True
        return self.bi.fill(values, known)

    def side_weight(self, s: int, softness: float = 0.6) -> np.ndarray:
        """(n,) 0..1, 1 on the subject's side s (+1 left), 0.5 on the midline; left + right = 1."""
        return 0.5 * (1.0 + np.tanh(s * self.v[:, 0] / softness))

    def jaw_weight(self) -> np.ndarray:
        """(n,) 1 on the mandible (lower lip, chin, jaw line), 0 on the upper lip and above; the mouth
        corners, shared by both lips, follow the jaw a third of the way."""
        a, v = self.a, self.v
        corner_y = v[[an.MOUTH_CORNER_L, an.MOUTH_CORNER_R], 1].mean()
        values = np.zeros((self.n, 1))
        known = np.zeros(self.n, dtype=bool)
        lower = np.concatenate([a.lower_lip, np.nonzero(v[:, 1] < corner_y - 1.2)[0]])
        upper = np.concatenate([a.upper_lip, np.nonzero(v[:, 1] > corner_y + 0.9)[0]])
        corners = [an.MOUTH_CORNER_L, an.MOUTH_CORNER_R, an.INNER_CORNER_L, an.INNER_CORNER_R]
        values[lower] = 1.0
        # Along the lower lip the share falls elliptically towards the corners: an oval opening.
        half_width = abs(v[an.MOUTH_CORNER_L, 0])
        t = np.clip(np.abs(v[a.lower_lip, 0]) / half_width, 0.0, 1.0)
        values[a.lower_lip, 0] = JAW_CORNER_SHARE + (1 - JAW_CORNER_SHARE) * np.sqrt(1 - t**2)
        values[corners] = JAW_CORNER_SHARE
        known[lower] = known[upper] = known[corners] = True
        return np.clip(self.bi.fill(values, known)[:, 0], 0.0, 1.0)

    def jaw_pivot(self) -> np.ndarray:
        """Temporomandibular axis point (on the midline): temple height minus 1.5 cm, 1 cm behind the
        face's side contour there."""
        temple = self.v[[an.TEMPLE_L, an.TEMPLE_R]].mean(axis=0)
        return np.array([0.0, temple[1] - 1.5, temple[2] - 1.0])

    def rotate_x(self, weight: np.ndarray, angle: float) -> np.ndarray:
        """Displacement of rotating each vertex by weight*angle about the X axis through jaw_pivot."""
        r = self.v - self.jaw_pivot()
        th = weight * angle
        c, s = np.cos(th), np.sin(th)
        y = r[:, 1] * c - r[:, 2] * s
        z = r[:, 1] * s + r[:, 2] * c
        return np.column_stack([np.zeros(self.n), y - r[:, 1], z - r[:, 2]])

    def lid_gap(self, side: an.Side) -> np.ndarray:
        """Per upper-lid vertex: the point on the lower lid at the same x, (k, 3)."""
        s = np.sign(self.v[side.eye_outer, 0])
        chain = np.concatenate([[side.eye_inner], side.lower_lid, [side.eye_outer]])
        key = s * self.v[chain, 0]
        order = np.argsort(key)
        q = s * self.v[side.upper_lid, 0]
        return np.column_stack([np.interp(q, key[order], self.v[chain[order], d]) for d in range(3)])

    # -- eyes and brows -----------------------------------------------------------------------
    def eye(self, side: an.Side, upper: float, lower: float, shift_x: float = 0.0,
            cheek_up: float = 0.0) -> np.ndarray:
        """Upper lid moves `upper` of the way to the lower lid (negative: opens), lower lid
        moves `lower` of the way up; both shift by shift_x cm; corners stay."""
        target = self.lid_gap(side)
        gap = target - self.v[side.upper_lid]
        up_disp = upper * gap
        low_disp = np.zeros((len(side.lower_lid), 3))
        low_disp[:, 1] = lower * np.interp(np.arange(len(side.lower_lid)),
                                           np.linspace(0, len(side.lower_lid) - 1, len(gap)), -gap[:, 1])
        if upper < 0:  # opening: lift straight up, not along the (downward) gap direction
            up_disp = np.zeros_like(gap)
            up_disp[:, 1] = -upper * np.abs(gap[:, 1])
        up_disp[:, 0] += shift_x
        low_disp[:, 0] += shift_x
        handles = [(side.upper_lid, up_disp), (side.lower_lid, low_disp),
                   (np.array([side.eye_inner, side.eye_outer]), np.zeros((2, 3))),
                   (side.brow, np.zeros((len(side.brow), 3)))]
        field = self.field(handles, radius=1.6)
        if cheek_up:
            s = np.sign(self.v[side.eye_outer, 0])
            cheek = an.CHEEKBONE_L if s > 0 else an.CHEEKBONE_R
            field += self.field([(np.array([cheek]), np.array([0.0, cheek_up, 0.05]))], radius=2.2,
                                still=np.concatenate([side.upper_lid, side.brow, self.a.lips]))
        return field

    def brow(self, side: an.Side, inner_up: float, outer_up: float, inward: float = 0.0) -> np.ndarray:
        """Brow vertices raised by a ramp from inner_up (medial end) to outer_up (lateral end), cm."""
        s = np.sign(self.v[side.eye_outer, 0])
        x = s * self.v[side.brow, 0]
        t = (x - x.min()) / max(np.ptp(x), 1e-9)
        disp = np.zeros((len(side.brow), 3))
        disp[:, 1] = inner_up * (1 - t) + outer_up * t
        disp[:, 0] = -s * inward * (1 - t)
        disp[:, 2] = -0.15 * np.abs(disp[:, 1]) * (disp[:, 1] < 0)
        other = self.a.side(-int(s))
        still = np.concatenate([side.lower_lid, [side.eye_inner, side.eye_outer], other.brow, self.a.midline[
            self.v[self.a.midline, 1] < self.v[an.GLABELLA, 1]]])
        return self.field([(side.brow, disp)], radius=2.5, still=still)

    # -- mouth ------------------------------------------------------------------------------------
    def corner(self, s: int, disp: np.ndarray, radius: float = 2.6, lips_follow: float = 1.0) -> np.ndarray:
        """Mouth corner on side s displaced by disp (cm, x positive = outwards), cheek follows."""
        outer_c, inner_c = (an.MOUTH_CORNER_L, an.INNER_CORNER_L) if s > 0 else (an.MOUTH_CORNER_R, an.INNER_CORNER_R)
        d = np.array([s * disp[0], disp[1], disp[2]])
        other = (an.MOUTH_CORNER_R, an.INNER_CORNER_R) if s > 0 else (an.MOUTH_CORNER_L, an.INNER_CORNER_L)
        still = np.array(list(other) + [an.NOSE_TIP, an.CHIN, an.ALA_L, an.ALA_R])
        return self.field([(np.array([outer_c, inner_c]), np.stack([d, d * lips_follow]))], radius, still)

    def lips_move(self, upper: np.ndarray, lower: np.ndarray, weight: np.ndarray | None = None,
                  radius: float = 1.5, corners: np.ndarray | None = None) -> np.ndarray:
        """Upper and lower lip vertices displaced (3,) each, optionally scaled by a per-vertex weight."""
        a = self.a
        w = np.ones(self.n) if weight is None else weight
        cidx = np.array([an.MOUTH_CORNER_L, an.MOUTH_CORNER_R, an.INNER_CORNER_L, an.INNER_CORNER_R])
        cdisp = np.zeros((4, 3)) if corners is None else corners
        handles = [(a.upper_lip, w[a.upper_lip, None] * upper), (a.lower_lip, w[a.lower_lip, None] * lower),
                   (cidx, cdisp * w[cidx, None])]
        return self.field(handles, radius, still=np.array([an.NOSE_TIP, an.ALA_L, an.ALA_R]))

    def region_push(self, centre: int, disp: np.ndarray, radius: float, still: np.ndarray) -> np.ndarray:
        return self.field([(np.array([centre]), disp)], radius, still)

    # -- the vocabulary ---------------------------------------------------------------------------
    def left_shapes(self) -> dict[str, np.ndarray]:
        """The subject's-left (and unsided) shapes; the right ones are mirrored from these."""
        a, L = self.a, self.a.left
        sw = self.side_weight(+1)
        jaw_w = self.jaw_weight()
        # Opening, the lips part more than the chin drops: the upper lip rises a little and the
        # lower lip is stretched down beyond the rigid jaw motion.
        # The corners draw in a little as the mouth becomes an oval.
        inward = np.array([[-0.3, 0, 0], [0.3, 0, 0], [-0.3, 0, 0], [0.3, 0, 0]])
        jaw_open = self.rotate_x(jaw_w, JAW_OPEN_RAD) + self.lips_move(
            np.array([0.0, 0.20, 0.0]), np.array([0.0, -0.30, -0.05]), corners=inward)
        lips = a.lips
        normal_out = np.array([0.55, 0.0, 0.45])
        shapes = {
            "eyeBlink_L": self.eye(L, upper=0.92, lower=0.08),
            "eyeSquint_L": self.eye(L, upper=0.12, lower=0.30, cheek_up=0.25),
            "eyeWide_L": self.eye(L, upper=-0.45, lower=-0.05),
            "eyeLookUp_L": self.eye(L, upper=-0.30, lower=-0.10),
            "eyeLookDown_L": self.eye(L, upper=0.50, lower=-0.10),
            "eyeLookIn_L": self.eye(L, upper=0.02, lower=0.0, shift_x=-0.08),
            "eyeLookOut_L": self.eye(L, upper=0.02, lower=0.0, shift_x=0.08),
            "browDown_L": self.brow(L, inner_up=-0.55, outer_up=-0.30, inward=0.25),
            "browInnerUp_L": self.brow(L, inner_up=0.70, outer_up=0.10),
            "browOuterUp_L": self.brow(L, inner_up=0.10, outer_up=0.65),
            "cheekPuff_L": self.region_push(an.CHEEK_L, 1.0 * normal_out, 3.0, still=np.concatenate([lips, a.nose])),
            "cheekSquint_L": self.region_push(an.CHEEKBONE_L, np.array([0.05, 0.35, 0.1]), 2.2,
                                              still=np.concatenate([L.upper_lid, L.brow, lips])),
            "noseSneer_L": self.region_push(an.ALA_L, np.array([0.05, 0.50, 0.05]), 1.8,
                                            still=np.concatenate([lips[:-4], [an.NOSE_TIP]])),
            "mouthSmile_L": self.corner(+1, np.array([0.55, 0.75, -0.35])),
            "mouthFrown_L": self.corner(+1, np.array([0.05, -0.50, -0.05])),
            "mouthDimple_L": self.corner(+1, np.array([0.35, 0.0, -0.40])),
            "mouthStretch_L": self.corner(+1, np.array([0.50, -0.30, -0.15]))
            + self.lips_move(np.zeros(3), np.array([0.0, -0.15, 0.0]), sw),
            # ARKit: "upward compression of the lower lip" on that side, lips pressed together.
            "mouthPress_L": self.lips_move(np.array([0.0, -0.10, -0.12]), np.array([0.0, 0.25, -0.15]), sw,
                                           corners=np.array([[0.1, 0, 0], [0, 0, 0], [0.1, 0, 0], [0, 0, 0]]))
            + self.region_push(an.CHIN, np.array([0.0, 0.12, 0.05]), 2.0, still=a.upper_lip) * sw[:, None],
            "mouthLowerDown_L": self.lips_move(np.zeros(3), np.array([0.0, -0.45, -0.05]), sw),
            "mouthUpperUp_L": self.lips_move(np.array([0.0, 0.55, 0.10]), np.zeros(3), sw),
            "jawOpen": jaw_open,
            "jawForward": self._jaw_translate(jaw_w, np.array([0.0, 0.0, 0.8])),
            "jawLeft": self._jaw_translate(jaw_w, np.array([0.9, 0.0, 0.0])),
            "mouthLeft": self.lips_move(np.array([0.8, 0.0, -0.05]), np.array([0.8, 0.0, -0.05]),
                                        corners=np.array([[0.8, 0, -0.1]] * 4), radius=2.2),
            "mouthClose": self._mouth_close(jaw_open),
            "mouthFunnel": self._purse(forward=0.55, inward=0.40, open_=0.25),
            "mouthPucker": self._purse(forward=0.80, inward=0.75, open_=0.0),
            "mouthRollLower": self.lips_move(np.zeros(3), np.array([0.0, 0.35, -0.50])),
            "mouthRollUpper": self.lips_move(np.array([0.0, -0.35, -0.50]), np.zeros(3)),
            # the lower lip pushes the closed upper lip up and both pout forward
            "mouthShrugLower": self.lips_move(np.array([0.0, 0.12, 0.12]), np.array([0.0, 0.25, 0.30]))
            + self.region_push(an.CHIN, np.array([0.0, 0.3, 0.1]), 2.0, still=a.upper_lip),
            "mouthShrugUpper": self.lips_move(np.array([0.0, 0.35, 0.12]), np.zeros(3)),
        }
        return shapes

    def _jaw_translate(self, weight: np.ndarray, disp: np.ndarray) -> np.ndarray:
        return weight[:, None] * disp[None, :]

    def _mouth_close(self, jaw_open: np.ndarray) -> np.ndarray:
        """Lips meet while the jaw is open: the lower lip undoes 60% of jawOpen, the upper lip follows
        40% of it (so jawOpen + mouthClose has closed lips)."""
        a = self.a
        full_turn = self.rotate_x(np.ones(self.n), JAW_OPEN_RAD)
        return self.field([(a.lower_lip, -0.6 * jaw_open[a.lower_lip]), (a.upper_lip, 0.4 * full_turn[a.upper_lip])],
                          radius=1.8, still=np.array([an.NOSE_TIP, an.CHIN]))

    def _purse(self, forward: float, inward: float, open_: float) -> np.ndarray:
        """Lips forward and corners towards the midline; open_ cm parts them at the centre."""
        a = self.a
        xu, xl = self.v[a.upper_lip, 0], self.v[a.lower_lip, 0]
        width = abs(self.v[an.MOUTH_CORNER_L, 0])
        up = np.column_stack([-inward * xu / width, open_ * (1 - np.abs(xu) / width),
                              np.full(len(xu), forward)])
        lo = np.column_stack([-inward * xl / width, -open_ * (1 - np.abs(xl) / width),
                              np.full(len(xl), forward)])
        cidx = np.array([an.MOUTH_CORNER_L, an.MOUTH_CORNER_R, an.INNER_CORNER_L, an.INNER_CORNER_R])
        cd = np.column_stack([-inward * np.sign(self.v[cidx, 0]), np.zeros(4), np.full(4, forward * 0.6)])
        return self.field([(a.upper_lip, up), (a.lower_lip, lo), (cidx, cd)], radius=2.0,
                          still=np.array([an.NOSE_TIP, an.ALA_L, an.ALA_R]))

    def all_shapes(self) -> dict[str, np.ndarray]:
        """All 53 names (arkit.NAMES), (468, 3) float64 each; _R shapes are exact mirrors of _L."""
        left = self.left_shapes()
        out: dict[str, np.ndarray] = {}
        for name in NAMES:
            if name in left:
                out[name] = left[name]
            elif mirror(name) in left:
                out[name] = mirror_field(left[mirror(name)], self.sigma)
            else:
                raise KeyError(f"no authored shape for {name}")
        return out
