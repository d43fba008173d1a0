"""The ICT pack's own whole head (issue 14): ICT-FaceKit's head-and-neck surface with its mouth and
eye sockets, joined to the face region vertex for vertex, its eyeballs, teeth, gums and tongue.

The source regions (README beside the .npz) share vertices with the face region, so the face's
vertices stay the first n_face of the head mesh, as in facemodel.head. At build time the person's
ICT identity is the least-squares fit of b0 to the face's identity modes; every region takes that
identity, and the rest of b0 (refinement, bundle adjustment) spreads to the head through the same
harmonic follow map as the generated head (the neck cut held still); the eyeballs follow their eye
corners, the upper teeth and gums the upper lip, the lower ones and the tongue the lower lip and the
chin. Each part's morph targets are what follows the face plus ICT's own expression of the part
beyond that (jawOpen turns the lower teeth, gums and tongue; the sockets open with the jaw). ICT
has no eye rotation or tongueOut: eyeLook* turn the eyeballs about their fitted centres by
head_parts' gaze angles and tongueOut pushes the tongue's front out, as on the generated head.
Model frame, cm (docs/conventions.md). Never committed: the arrays are built from the source into
the cache (library.load_ict_head).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import NAMES
from magicmirror.facemodel.head import (
    CHIN,
    FIT_FIRST_RING,
    GLABELLA,
    TEMPLE_L,
    Head,
    _corners,
    face_loops,
    follow_map,
    iod_of,
)
from magicmirror.facemodel.head_parts import (
    GUM,
    TEETH,
    TONGUE,
    HeadPart,
    _lip_sets,
    eye_texture,
    gaze_targets,
    polar_eye_uv,
)
from magicmirror.facemodel.head_shape import HeadShape, head_shape_for_face
from magicmirror.facemodel.pack import FaceModel
from magicmirror.perception.topology import FACE_OVAL

HEAD_BUILD_VERSION = 1
N_IDENTITY = 40           # identity modes fitted to b0 (the coarse fit's count)
IDENTITY_RIDGE = 1e-3     # of the modes' mean squared norm: a whisper of N(0, 1) prior
HEAD_REGIONS = ("head_and_neck", "mouth_socket", "eye_socket_left", "eye_socket_right")
JAW_SHARE = 0.3           # a teeth/gum vertex moving this share of its part's most under jawOpen is the jaw's
FOLLOW_LIP_VERTICES = 6   # lip vertices an inner part follows (evenly spaced along the lip)
OWN_MOTION_CM = 0.05      # an expression moving a part less than this in ICT only lets it follow the face
MIN_TARGET_CM = 0.005     # an inner part's morph target under 50 µm everywhere is left out of the GLB
PART_COLOURS = {"teeth": TEETH, "gum": GUM, "tongue": TONGUE}


@dataclass(frozen=True)
class IctHeadSource:
    """ICT's regions beyond the face, gathered from the source arrays (cm, model frame).

    vertex_ids (m,) the source vertices used (all >= n_face); neutral (m, 3); identity (k, m, 3);
    expression (53, m, 3) in arkit.NAMES order; head_triangles (f, 3) in source numbering (face
    vertices < n_face); head_uv (f, 3, 2) their source uv (the head's tile: u in [1, 2]);
    head_socket (f,) bool the sockets' triangles; eye_l / eye_r / teeth / tongue triangles (·, 3)
    in source numbering; teeth_gum (f_teeth,) bool the gums' triangles among teeth's."""

    n_face: int
    vertex_ids: np.ndarray
    neutral: np.ndarray
    identity: np.ndarray
    expression: np.ndarray
    head_triangles: np.ndarray
    head_uv: np.ndarray
    head_socket: np.ndarray
    eye_l: np.ndarray
    eye_r: np.ndarray
    teeth: np.ndarray
    teeth_gum: np.ndarray
    tongue: np.ndarray

    ARRAYS = ("vertex_ids", "neutral", "identity", "expression", "head_triangles", "head_uv", "head_socket",
              "eye_l", "eye_r", "teeth", "teeth_gum", "tongue")

    def local(self, ids: np.ndarray) -> np.ndarray:
        """Source vertex ids (>= n_face) -> rows of neutral / identity / expression."""
        return np.searchsorted(self.vertex_ids, ids)


def _region(arrays: dict, name: str) -> tuple[int, int, np.ndarray]:
    names = [str(s) for s in arrays["region_names"]]
    if name not in names:
        raise InputError(f"ICT-FaceKit source has no {name!r} region")
    v0, v1, p0, p1 = (int(x) for x in arrays["region_ranges"][names.index(name)])
    poly = arrays["triangle_polygon"]
    return v0, v1, (poly >= p0) & (poly < p1)


def _components(triangles: np.ndarray, n: int) -> np.ndarray:
    """(n,) connected-component label of each vertex over the triangles' edges."""
    t = np.asarray(triangles)
    graph = sp.coo_matrix((np.ones(t.size), (t.ravel(), np.roll(t, 1, axis=1).ravel())), shape=(n, n))
    return csgraph.connected_components(graph, directed=False)[1]


def _outer_eyeball(arrays: dict, name: str) -> np.ndarray:
    """The eyeball region's outer shell (ICT models the eye as two nested shells; the inner one is
    hidden): triangles (f, 3) in source numbering."""
    v0, v1, mask = _region(arrays, name)
    tris = arrays["triangles"][mask]
    label = _components(tris - v0, v1 - v0)
    points = arrays["neutral"][v0:v1]
    best, spread = None, -1.0
    for c in np.unique(label[np.unique(tris - v0)]):
        p = points[label == c]
        s = float(np.linalg.norm(p - p.mean(axis=0), axis=1).mean())
        if s > spread:
            best, spread = c, s
    return tris[label[tris[:, 0] - v0] == best]


def _tongue_triangles(arrays: dict, jaw: np.ndarray) -> np.ndarray:
    """(f,) bool over gums_and_tongue's triangles: the tongue's uv islands (narrow, moving with the
    jaw, and reaching up towards the teeth; the mouth's floor, cheeks and palate are other islands)."""
    v0, v1, mask = _region(arrays, "gums_and_tongue")
    tris, corner_uv = arrays["triangles"][mask], arrays["triangle_uv"][mask]
    used, local = np.unique(corner_uv, return_inverse=True)
    island = _components(local.reshape(-1, 3), len(used))[local.reshape(-1, 3)[:, 0]]
    neutral = arrays["neutral"]
    tongue = np.zeros(len(tris), bool)
    for c in np.unique(island):
        v = np.unique(tris[island == c])
        p = neutral[v]
        if np.abs(p[:, 0]).max() < 2.2 and jaw[v].mean() > 1.0 and p[:, 1].max() > -3.0:
            tongue |= island == c
    if not tongue.any():
        raise InputError("ICT-FaceKit: no tongue found in the gums_and_tongue region")
    return tongue


def ict_head_arrays(arrays: dict, n_identity: int = N_IDENTITY) -> IctHeadSource:
    """Gather the head's regions from ICT-FaceKit Light's source arrays (ict.py's npz)."""
    from magicmirror.facemodel.ict import face_region

    n_face, _ = face_region(arrays)
    tri, uv, tri_uv = arrays["triangles"], arrays["uv"], arrays["triangle_uv"]
    names = [str(s) for s in arrays["expression_names"]]
    order = [names.index(k) for k in NAMES]
    masks = [_region(arrays, r)[2] for r in HEAD_REGIONS]
    head_mask = np.logical_or.reduce(masks)
    socket = np.logical_or.reduce(masks[1:])[head_mask]
    jaw = np.linalg.norm(arrays["expression_modes"][names.index("jawOpen")], axis=1)
    _, _, gums_mask = _region(arrays, "gums_and_tongue")
    tongue_sel = _tongue_triangles(arrays, jaw)
    _, _, teeth_mask = _region(arrays, "teeth")
    teeth = np.concatenate([tri[teeth_mask], tri[gums_mask][~tongue_sel]])
    teeth_gum = np.concatenate([np.zeros(int(teeth_mask.sum()), bool), np.ones(int((~tongue_sel).sum()), bool)])
    parts = {"head_triangles": tri[head_mask], "eye_l": _outer_eyeball(arrays, "eyeball_left"),
             "eye_r": _outer_eyeball(arrays, "eyeball_right"), "teeth": teeth, "tongue": tri[gums_mask][tongue_sel]}
    ids = np.unique(np.concatenate([t.ravel() for t in parts.values()]))
    ids = ids[ids >= n_face]
    if (tri[teeth_mask] < n_face).any() or (parts["eye_l"] < n_face).any():
        raise InputError("ICT-FaceKit: the teeth or eyeballs share vertices with the face")
    return IctHeadSource(
        n_face=int(n_face), vertex_ids=ids.astype(np.int64), neutral=arrays["neutral"][ids].astype(np.float32),
        identity=arrays["identity_modes"][:n_identity, ids].astype(np.float32),
        expression=arrays["expression_modes"][order][:, ids].astype(np.float32),
        head_uv=uv[tri_uv[head_mask]].astype(np.float32), head_socket=socket, teeth_gum=teeth_gum,
        **{k: v.astype(np.int64) for k, v in parts.items()})


def fit_identity(model: FaceModel, b0: np.ndarray, k: int) -> np.ndarray:
    """(k,) identity coefficients whose face best matches b0 (n_face, 3) cm (ridge least squares)."""
    modes = model.identity_modes[:k].astype(np.float64).reshape(k, -1)
    gram = modes @ modes.T
    ridge = IDENTITY_RIDGE * float(np.trace(gram)) / k
    rhs = modes @ (np.asarray(b0, np.float64) - model.neutral).ravel()
    return np.linalg.solve(gram + ridge * np.eye(k), rhs)


def _renumber(triangles: np.ndarray, src: IctHeadSource, keep_face: bool) -> tuple[np.ndarray, np.ndarray]:
    """(part vertex ids in source numbering (p,), triangles over them (f, 3)); face vertices keep
    their numbers when keep_face (the head part: its first n_face vertices are b0)."""
    if keep_face:
        rest = np.unique(triangles[triangles >= src.n_face])
        ids = np.concatenate([np.arange(src.n_face), rest])
    else:
        ids = np.unique(triangles)
    return ids, np.searchsorted(ids, triangles)


def _boundary_vertices(triangles: np.ndarray) -> np.ndarray:
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    present = {(int(a), int(b)) for a, b in edges}
    return np.array(sorted({a for a, b in present if (b, a) not in present}), np.int64)


def _rings_from(triangles: np.ndarray, n: int, seeds: np.ndarray) -> np.ndarray:
    """(n,) edge hops from the nearest seed vertex (inf where unreachable)."""
    t = np.asarray(triangles)
    graph = sp.coo_matrix((np.ones(t.size), (t.ravel(), np.roll(t, 1, axis=1).ravel())), shape=(n, n)).tocsr()
    return csgraph.dijkstra(graph, directed=False, indices=seeds, unweighted=True, min_only=True)


def _subsample(loop: np.ndarray, count: int) -> np.ndarray:
    return loop[np.linspace(0, len(loop) - 1, min(count, len(loop))).round().astype(int)]


def _rows(n: int, jaw: np.ndarray, upper: np.ndarray, lower: np.ndarray, chin: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, K) follow rows: the jaw's vertices follow the lower lip and the chin (half each), the
    others the upper lip."""
    k = max(len(upper), len(lower) + 1)
    index, weight = np.zeros((n, k), np.int64), np.zeros((n, k))
    index[~jaw, :len(upper)], weight[~jaw, :len(upper)] = upper, 1.0 / len(upper)
    index[jaw, :len(lower)], weight[jaw, :len(lower)] = lower, 0.5 / len(lower)
    index[jaw, len(lower)], weight[jaw, len(lower)] = chin, 0.5
    return index, weight


def _sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) of the least-squares sphere through the points (m, 3)."""
    a = np.concatenate([2 * points, np.ones((len(points), 1))], axis=1)
    sol = np.linalg.lstsq(a, (points ** 2).sum(axis=1), rcond=None)[0]
    centre = sol[:3]
    return centre, float(np.sqrt(sol[3] + centre @ centre))


def eyeball_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) of an eyeball (m, 3) cm looking along +Z: the sphere through its
    vertices, refitted without the cornea's bulge in front."""
    centre, radius = _sphere(points)
    for _ in range(2):
        centre, radius = _sphere(points[points[:, 2] - centre[2] < 0.5 * radius])
    return centre, radius


def _own_targets(part: HeadPart, own: np.ndarray, face_modes: np.ndarray, skip: np.ndarray | None = None
                 ) -> dict[str, np.ndarray]:
    """{name: (n, 3)} for the expressions that move the part itself in ICT (own (53, n, 3), more
    than OWN_MOTION_CM): ICT's motion beyond what following the face's ICT expression (face_modes
    (53, n_face, 3)) gives; rows `skip` (the face's own) are 0. The part only follows the face in
    the others (ICT's upper teeth do not smile; here they follow the upper lip, as on the live wire)."""
    out = {}
    for i, name in enumerate(NAMES):
        if np.abs(own[i]).max(initial=0.0) > OWN_MOTION_CM:
            extra = own[i] - part.follow(face_modes[i])
            if skip is not None:
                extra[skip] = 0.0
            out[name] = extra
    return out


def _flat_texture(colours: list[np.ndarray]) -> np.ndarray:
    """(4, 4 * len, 3) uint8: one flat block per colour (u = (i + 0.5) / len)."""
    return np.concatenate([np.broadcast_to(np.asarray(c, np.float64), (4, 4, 3)) for c in colours],
                          axis=1).astype(np.uint8)


def build_ict_head(b0: np.ndarray, model: FaceModel, src: IctHeadSource, landmarks: np.ndarray,
                   eye_colour=(92, 64, 44)) -> Head:
    """The ICT head around the reconstructed face b0 (n_face, 3) cm of the ICT pack `model`;
    landmarks (468, 3) MediaPipe's points on b0; eye_colour the iris's RGB."""
    v = np.asarray(b0, np.float64)
    if v.shape != (src.n_face, 3) or model.n_vertices != src.n_face:
        raise InputError(f"ICT head: face of {v.shape} for a pack of {model.n_vertices} and a source of {src.n_face}")
    faces = np.asarray(model.triangles, np.int64)
    loops = face_loops(v, faces)
    s = iod_of(v, loops) / 6.3
    alpha = fit_identity(model, v, src.identity.shape[0])
    rest = src.neutral + np.tensordot(alpha, src.identity, axes=1)           # (m, 3): ICT's regions, this identity
    correction = v - (model.neutral + np.tensordot(alpha, model.identity_modes[:len(alpha)], axes=1))
    face_modes = np.asarray(model.expression_modes, np.float64)

    # head: the face, then head-and-neck and the sockets
    ids, tris = _renumber(np.concatenate([faces, src.head_triangles]), src, keep_face=True)
    vertices = np.concatenate([v, rest[src.local(ids[src.n_face:])]])
    still = np.zeros(len(ids), bool)
    still[_boundary_vertices(tris)] = True      # the neck's cut (the mesh's only open edge)
    still[:src.n_face] = False
    index, weight = follow_map(len(vertices), tris, src.n_face, still)
    head = HeadPart("head", vertices, tris, None, index, weight)
    head.vertices[src.n_face:] += head.follow(correction)[src.n_face:]
    own = np.zeros((len(NAMES), len(ids), 3))
    own[:, src.n_face:] = src.expression[:, src.local(ids[src.n_face:])]
    head.targets = _own_targets(head, own, face_modes, skip=np.arange(src.n_face))

    socket_vertices = np.unique(tris[len(faces):][src.head_socket])
    rings = _rings_from(tris, len(vertices), np.arange(src.n_face))
    fit_mask = (rings >= FIT_FIRST_RING) & ~still
    fit_mask[socket_vertices] = False

    parts = [head]
    centres, radii = [], []
    for name, part_tris, loop, side in (("eye_L", src.eye_l, loops.eye_l, +1), ("eye_R", src.eye_r, loops.eye_r, -1)):
        ids_e, t = _renumber(part_tris, src, keep_face=False)
        corners = _corners(v, loop)
        index = np.broadcast_to(corners, (len(ids_e), 2)).copy()
        eye = HeadPart(name, rest[src.local(ids_e)], t, None, index, np.full(index.shape, 0.5),
                       min_target_cm=MIN_TARGET_CM)
        eye.vertices = eye.vertices + eye.follow(correction)
        centre, radius = eyeball_sphere(eye.vertices)
        targets = _own_targets(eye, src.expression[:, src.local(ids_e)].astype(np.float64), face_modes)
        for key, turn in gaze_targets(eye.vertices - centre, side).items():
            targets[key] = targets.get(key, 0.0) + turn
        eye.targets = targets
        eye.uv = polar_eye_uv(eye.vertices - centre, t, radius)
        eye.texture = eye_texture(eye_colour)
        parts.append(eye)
        centres.append(centre)
        radii.append(radius)

    upper, lower = _lip_sets(v, loops.mouth)
    upper, lower = _subsample(upper, FOLLOW_LIP_VERTICES), _subsample(lower, FOLLOW_LIP_VERTICES)
    chin = int(np.argmin(np.linalg.norm(v - landmarks[CHIN], axis=1)))
    jaw_index = NAMES.index("jawOpen")
    for name, part_tris in (("teeth", src.teeth), ("tongue", src.tongue)):
        ids_p, t = _renumber(part_tris, src, keep_face=False)
        own_p = src.expression[:, src.local(ids_p)].astype(np.float64)
        moving = np.linalg.norm(own_p[jaw_index], axis=1)
        jaw = moving > JAW_SHARE * moving.max()
        index, weight = _rows(len(ids_p), jaw, upper, lower, chin)
        part = HeadPart(name, rest[src.local(ids_p)], t, None, index, weight, min_target_cm=MIN_TARGET_CM)
        part.vertices = part.vertices + part.follow(correction)
        part.targets = _own_targets(part, own_p, face_modes)
        if name == "teeth":
            colours = [PART_COLOURS["teeth"], PART_COLOURS["gum"]]
            block = np.where(src.teeth_gum, 0.75, 0.25)
        else:
            colours = [PART_COLOURS["tongue"]]
            block = np.full(len(t), 0.5)
            z = part.vertices[:, 2]
            front = np.clip((z - z.min()) / max(np.ptp(z), 1e-9), 0.0, 1.0) ** 2
            part.targets["tongueOut"] = part.targets.get("tongueOut", 0.0) + front[:, None] * np.array(
                [0.0, 0.25 * s, 2.0 * s])
        part.uv = np.stack([np.repeat(block[:, None], 3, axis=1), np.full((len(t), 3), 0.5)], axis=-1)
        part.texture = _flat_texture(colours)
        parts.append(part)

    shape = _placed_template(iod_of(v, loops), landmarks, head.vertices[src.n_face:], head.vertices[still])
    # The face region reaches past the hairline and under the chin, so the face's outline where
    # hair begins (texture.head_fill's hair pixels) is MediaPipe's face oval, not the region's edge.
    oval = np.array([int(np.argmin(np.linalg.norm(v - landmarks[i], axis=1))) for i in FACE_OVAL])
    return Head(parts, src.n_face, len(model.triangles), np.zeros((0, 3, 2)), None, shape, np.asarray(centres),
                float(np.mean(radii)), still, fit_mask=fit_mask, chin_height=float(landmarks[CHIN][1]),
                outline=oval)


def _placed_template(iod_cm: float, landmarks: np.ndarray, rest: np.ndarray, cut: np.ndarray) -> HeadShape:
    """The generated template placed on this face (head_shape, from its landmarks (468, 3) and
    inter-ocular distance), its ears moved onto ICT's ears (rest (m, 3): the head's other vertices; their
    outermost point at the template's ear height) and its neck cut at ICT's (cut (k, 3)): what
    the hair prior and the silhouette voters read."""
    shape = head_shape_for_face(landmarks[GLABELLA], landmarks[CHIN], landmarks[TEMPLE_L], iod_cm)
    band = np.abs(rest[:, 1] - shape.ear_centre[1]) < shape.ear_axes[1]
    side = rest[band & (rest[:, 0] > 0)]
    ear = shape.ear_centre
    if len(side):
        tip = side[np.argmax(side[:, 0])]
        ear = np.array([tip[0] - shape.ear_axes[0], tip[1], tip[2]])
    neck_cut = float(cut[:, 1].max()) if len(cut) else shape.neck_cut_y
    return dataclasses.replace(shape, ear_centre=ear, neck_cut_y=neck_cut)
