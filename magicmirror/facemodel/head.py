"""A whole head around a face mesh: cranium, ears, neck to a flat cut, eye sockets and a mouth
cavity, joined to the face vertex for vertex, plus eyeballs, teeth and a tongue (head_parts.py).

The face (a disc with eye and mouth holes, e.g. the builtin 468-vertex pack) keeps its vertices as
the first n_face of the head mesh. The head sheet grows from the face's outline onto the generated
template (head_shape.py); sockets grow from the holes. Everything not on the face follows the face
through one fixed, smooth linear map (`follow`): the harmonic extension of the face's displacement
over the head mesh with the neck cut held still, truncated to FOLLOW_K face vertices per vertex.
Model frame, cm (docs/conventions.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from magicmirror.errors import InputError
from magicmirror.facemodel.head_parts import HeadPart, eye_part, teeth_part, tongue_part
from magicmirror.facemodel.head_shape import HeadShape, cast_rays, head_shape_for_face
from magicmirror.facemodel.polar_sheet import grow_sheet

FOLLOW_K = 12
HEAD_AZIMUTHS, HEAD_RINGS = 160, 56
FIT_FIRST_RING = 5  # silhouette fitting leaves the first rings next to the face as grown
SOCKET_AZIMUTHS, SOCKET_RINGS = 32, 6
SHEET_V0 = 0.06  # head-texture rows below this hold the cavity colour (sockets, mouth)
CAVITY_UV = (0.5, 0.02)
HEAD_PAD = 0.008  # of the head texture's side: its border in the atlas (8 texels of 1024)
CHIN, GLABELLA, TEMPLE_L = 152, 168, 454  # MediaPipe landmark numbers


@dataclass(frozen=True)
class FaceLoops:
    """Boundary loops of the face mesh, each in the face triangles' winding order: outline, the
    subject's left and right eye openings, the mouth opening (vertex indices)."""

    outline: np.ndarray
    eye_l: np.ndarray
    eye_r: np.ndarray
    mouth: np.ndarray


@dataclass
class Head:
    """parts: head first (its first n_face vertices are the face), then eye_L, eye_R, teeth,
    tongue; face_triangles: how many of the head's triangles are the face's (listed first);
    sheet_uv (f_rest, 3, 2): head-texture corners of the other head triangles; grid (R+1, N+1, 3):
    the head sheet over its texture's (u, v) (polar_sheet.Sheet.grid), or None for a head with its
    own texture layout (the ICT pack's, facemodel.ict_head); shape: the template (for the ICT head,
    placed on its face and ears: the hair prior and the silhouette voters read it). fit_mask (n_head,)
    bool: the vertices a silhouette fit may move when the head is not a grown sheet; chin_height:
    the chin's height (cm) when the face reaches below it; outline: the face's outline where the
    hair begins (head vertex indices, in order) when there is no grid."""

    parts: list[HeadPart]
    n_face: int
    face_triangles: int
    sheet_uv: np.ndarray
    grid: np.ndarray | None
    shape: HeadShape
    eye_centres: np.ndarray  # (2, 3) left, right
    eye_radius: float
    still: np.ndarray  # (n_head,) bool: the neck cut's vertices, which nothing moves
    fit_mask: np.ndarray | None = None
    chin_height: float | None = None
    outline: np.ndarray | None = None

    @property
    def chin_y(self) -> float:
        """The chin's height (cm): the face's lowest point unless chin_height says otherwise."""
        if self.chin_height is not None:
            return self.chin_height
        return float(self.part("head").vertices[:self.n_face, 1].min())

    def outline_points(self) -> np.ndarray:
        """(m, 3) the face's outline on the head, in order (cm)."""
        if self.grid is not None:
            return self.grid[0]
        return self.part("head").vertices[self.outline]

    def part(self, name: str) -> HeadPart:
        return next(p for p in self.parts if p.name == name)

    def movable(self, first_ring: int = FIT_FIRST_RING) -> np.ndarray:
        """(n_head,) bool: head-sheet vertices from ring `first_ring` on (the rings next to the
        face stay, so the join keeps its shape), the neck cut excluded; sockets excluded (a head
        without a grid: its fit_mask)."""
        if self.fit_mask is not None:
            return self.fit_mask
        n = len(self.part("head").vertices)
        index = np.arange(n) - self.n_face
        ring = index // HEAD_AZIMUTHS + 1
        sheet = (index >= 0) & (index <= (HEAD_RINGS - 1) * HEAD_AZIMUTHS)
        return sheet & (ring >= first_ring) & ~self.still

    def with_head_vertices(self, vertices: np.ndarray) -> Head:
        """The same head with its head part's vertices replaced (e.g. fitted to silhouettes); the
        texture grid follows them."""
        head = self.part("head")
        moved = HeadPart(head.name, np.asarray(vertices, np.float64), head.triangles, head.uv, head.follow_index,
                         head.follow_weight, head.targets, head.texture)
        if self.grid is None:
            return dataclasses.replace(self, parts=[moved, *self.parts[1:]])
        grid = self.grid.copy()
        sheet = moved.vertices[self.n_face:self.n_face + (HEAD_RINGS - 1) * HEAD_AZIMUTHS]
        grid[1:-1, :-1] = sheet.reshape(HEAD_RINGS - 1, HEAD_AZIMUTHS, 3)
        grid[1:-1, -1] = grid[1:-1, 0]
        grid[-1] = moved.vertices[self.n_face + (HEAD_RINGS - 1) * HEAD_AZIMUTHS]
        return dataclasses.replace(self, parts=[moved, *self.parts[1:]], grid=grid)


def _directed_boundary(triangles: np.ndarray) -> dict[int, int]:
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    present = {(int(a), int(b)) for a, b in edges}
    return {a: b for a, b in present if (b, a) not in present}


def face_loops(vertices: np.ndarray, triangles: np.ndarray) -> FaceLoops:
    """The outline and the three holes of a face disc, by size and position; InputError when the
    mesh is not a disc with an outline and three holes (two eyes, a mouth)."""
    nxt = _directed_boundary(np.asarray(triangles))
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        loops.append(np.asarray(loop, np.int64))
    if len(loops) != 4:
        raise InputError(f"head: the face mesh has {len(loops)} boundary loops, expected 4 (outline, eyes, mouth)")
    loops.sort(key=len, reverse=True)
    holes = sorted(loops[1:], key=lambda lp: vertices[lp, 1].mean())
    mouth, eyes = holes[0], holes[1:]
    eyes.sort(key=lambda lp: -vertices[lp, 0].mean())
    return FaceLoops(outline=loops[0], eye_l=eyes[0], eye_r=eyes[1], mouth=mouth)


def _oriented(tris: np.ndarray, uv: np.ndarray, face_triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flip a sheet's triangles (and uv corners) when they wind against the face across the loop."""
    face_edges = {(int(a), int(b)) for t in face_triangles for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    for t in tris:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            if (int(a), int(b)) in face_edges:
                return tris[:, ::-1].copy(), uv[:, ::-1].copy()
            if (int(b), int(a)) in face_edges:
                return tris, uv
    raise ValueError("sheet shares no edge with the face")


def _ellipsoid_radius(axes: np.ndarray) -> callable:
    def radius(d: np.ndarray) -> np.ndarray:
        return 1.0 / np.sqrt(((d / axes) ** 2).sum(axis=1))
    return radius


def _mouth_cavity(v: np.ndarray, loop: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """(centre (3,), semi-axes (3,)) of the mouth cavity behind the mouth opening."""
    c = v[loop].mean(axis=0)
    half_width = 0.5 * np.ptp(v[loop, 0])
    axes = np.array([max(half_width * 0.95, 1.5 * s), 1.7 * s, 2.2 * s])
    return c - np.array([0.0, 0.0, 2.4 * s]), axes


def eye_spheres(v: np.ndarray, loops: FaceLoops, s: float) -> tuple[np.ndarray, float]:
    """(centres (2, 3) left, right; radius) of eyeballs sitting behind the eye openings, clear of
    every lid vertex by 0.06 cm."""
    r = 1.2 * s
    centres = np.stack([v[lp].mean(axis=0) - np.array([0.0, 0.0, 1.0 * r]) for lp in (loops.eye_l, loops.eye_r)])
    clear = min(float(np.linalg.norm(v[lp] - c, axis=1).min()) for lp, c in zip((loops.eye_l, loops.eye_r), centres,
                                                                                 strict=True))
    return centres, float(min(r, clear - 0.06 * s))


def iod_of(v: np.ndarray, loops: FaceLoops) -> float:
    """Inter-ocular distance (cm): between the eye openings' centroids."""
    return float(np.linalg.norm(v[loops.eye_l].mean(axis=0) - v[loops.eye_r].mean(axis=0)))


def laplacian(n: int, triangles: np.ndarray) -> sp.csr_matrix:
    """Uniform graph Laplacian D - A of the mesh's edges, (n, n)."""
    i = np.concatenate([triangles[:, 0], triangles[:, 1], triangles[:, 2]])
    j = np.concatenate([triangles[:, 1], triangles[:, 2], triangles[:, 0]])
    a = sp.coo_matrix((np.ones(2 * len(i)), (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n)).tocsr()
    a.data[:] = 1.0
    return (sp.diags(np.asarray(a.sum(axis=1)).ravel()) - a).tocsr()


def follow_map(n_vertices: int, triangles: np.ndarray, n_face: int, still: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Harmonic extension weights: (n, K) face-vertex indices and (n, K) weights such that a free
    vertex moves by the weighted face displacements (face vertices: themselves; `still` (n,) bool
    vertices: not at all). Each row keeps its FOLLOW_K largest weights, rescaled to the row's sum."""
    lap = laplacian(n_vertices, triangles)
    free = np.flatnonzero((np.arange(n_vertices) >= n_face) & ~still)
    interface = np.unique(lap[free][:, :n_face].nonzero()[1])
    solve = spla.splu(lap[free][:, free].tocsc())
    dense = solve.solve(-lap[free][:, interface].toarray())  # (n_free, n_interface)
    order = np.argsort(-dense, axis=1)[:, :FOLLOW_K]
    top = np.take_along_axis(dense, order, axis=1)
    top = np.clip(top, 0.0, None)
    total, kept = dense.sum(axis=1, keepdims=True), np.maximum(top.sum(axis=1, keepdims=True), 1e-12)
    index = np.zeros((n_vertices, FOLLOW_K), np.int64)
    weight = np.zeros((n_vertices, FOLLOW_K), np.float64)
    index[:n_face, 0] = np.arange(n_face)
    weight[:n_face, 0] = 1.0
    index[free] = interface[order]
    weight[free] = top * (total / kept)
    return index, weight


def _smooth_free(vertices: np.ndarray, triangles: np.ndarray, fixed: np.ndarray, iterations: int) -> np.ndarray:
    """A few Laplacian smoothing steps of the vertices that are not `fixed` (ray-casting steps
    on the ears' rims and the neck's cut edge)."""
    lap = laplacian(len(vertices), triangles)
    degree = lap.diagonal()
    adjacency = sp.diags(degree) - lap
    v = vertices.copy()
    for _ in range(iterations):
        mean = (adjacency @ v) / np.maximum(degree, 1)[:, None]
        v[~fixed] = 0.5 * v[~fixed] + 0.5 * mean[~fixed]
    return v


def _head_mesh(face_v: np.ndarray, face_t: np.ndarray, loops: FaceLoops, shape: HeadShape, s: float,
               eye_centres: np.ndarray, eye_r: float):
    """(vertices, triangles, sheet uv (f_rest, 3, 2), grid, still mask) of face + head + sockets."""
    n_face = len(face_v)
    verts, tris, uvs = [face_v], [face_t], []
    head = grow_sheet(face_v[loops.outline], loops.outline, n_face, shape.centre, np.array([0.0, 0.0, 1.0]),
                      lambda d: cast_rays(d, shape), HEAD_AZIMUTHS, HEAD_RINGS, blend=0.22)
    t, uv = _oriented(head.triangles, head.uv, face_t)
    uv = uv.copy()
    uv[..., 1] = SHEET_V0 + (1.0 - SHEET_V0) * uv[..., 1]
    verts.append(head.vertices)
    tris.append(t)
    uvs.append(uv)
    base = n_face + len(head.vertices)
    mouth_c, mouth_axes = _mouth_cavity(face_v, loops.mouth, s)
    sockets = [(loops.eye_l, eye_centres[0], lambda d: np.full(len(d), eye_r + 0.12 * s)),
               (loops.eye_r, eye_centres[1], lambda d: np.full(len(d), eye_r + 0.12 * s)),
               (loops.mouth, mouth_c, _ellipsoid_radius(mouth_axes))]
    for loop, centre, radius in sockets:
        sheet = grow_sheet(face_v[loop], loop, base, centre, np.array([0.0, 0.0, 1.0]), radius,
                           SOCKET_AZIMUTHS, SOCKET_RINGS, blend=0.5)
        t, _ = _oriented(sheet.triangles, sheet.uv, face_t)
        verts.append(sheet.vertices)
        tris.append(t)
        uvs.append(np.broadcast_to(np.asarray(CAVITY_UV), (len(t), 3, 2)))
        base += len(sheet.vertices)
    vertices, triangles = np.concatenate(verts), np.concatenate(tris)
    fixed = np.zeros(len(vertices), bool)
    fixed[:n_face] = True
    vertices = _smooth_free(vertices, triangles, fixed, 3)
    still = vertices[:, 1] < shape.neck_cut_y + 0.8 * s
    still[:n_face] = False
    grid = head.grid.copy()
    grid[1:-1, :-1] = vertices[n_face:n_face + (HEAD_RINGS - 1) * HEAD_AZIMUTHS].reshape(HEAD_RINGS - 1, -1, 3)
    grid[1:-1, -1] = grid[1:-1, 0]
    return vertices, triangles, np.concatenate(uvs), grid, still


def _corners(v: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """(2,) the loop's vertices of least and greatest x (an eye opening's corners)."""
    return np.asarray(loop)[[np.argmin(v[loop, 0]), np.argmax(v[loop, 0])]]


def build_head(face_vertices: np.ndarray, face_triangles: np.ndarray, landmarks: np.ndarray | None = None,
               eye_colour=(92, 64, 44)) -> Head:
    """The whole head around a face mesh (n, 3) cm with (f, 3) triangles (a disc with eye and
    mouth holes); landmarks (468, 3) MediaPipe's points on it, which place the template (default:
    the first 468 vertices, the builtin pack's numbering); eye_colour: the iris's RGB."""
    v = np.asarray(face_vertices, np.float64)
    t = np.asarray(face_triangles, np.int64)
    lm = v[:468] if landmarks is None else np.asarray(landmarks, np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or lm.shape != (468, 3):
        raise InputError(f"head: face vertices {v.shape} and landmarks {lm.shape}, expected (n, 3) and (468, 3)")
    loops = face_loops(v, t)
    iod = iod_of(v, loops)
    s = iod / 6.3
    shape = head_shape_for_face(lm[GLABELLA], lm[CHIN], lm[TEMPLE_L], iod)
    chin = int(np.argmin(np.linalg.norm(v - lm[CHIN], axis=1)))
    eye_centres, eye_r = eye_spheres(v, loops, s)
    vertices, triangles, sheet_uv, grid, still = _head_mesh(v, t, loops, shape, s, eye_centres, eye_r)
    index, weight = follow_map(len(vertices), triangles, len(v), still)
    head = HeadPart("head", vertices, triangles, None, index, weight)
    mouth_c, mouth_axes = _mouth_cavity(v, loops.mouth, s)
    parts = [head,
             eye_part("eye_L", eye_centres[0], eye_r, _corners(v, loops.eye_l), +1, eye_colour),
             eye_part("eye_R", eye_centres[1], eye_r, _corners(v, loops.eye_r), -1, eye_colour),
             teeth_part(v, loops.mouth, mouth_c, mouth_axes, s, chin),
             tongue_part(v, loops.mouth, mouth_c, mouth_axes, s, chin)]
    return Head(parts, len(v), len(t), sheet_uv, grid, shape, eye_centres, eye_r, still)


def atlas_uv(head: Head, face_uv: np.ndarray, face_triangle_uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The head mesh's texture coordinates in the atlas [face texture | head texture] (side by
    side, each half square): (uv (m, 2), triangle_uv (f, 3)) for the head part's triangles."""
    face_corners = np.asarray(face_uv, np.float64)[np.asarray(face_triangle_uv)]  # (f_face, 3, 2)
    face_corners = face_corners * np.array([0.5, 1.0])
    # The head texture sits HEAD_PAD in from the head half's edges (see pad_head_texture), so that
    # filtering never mixes in the face half.
    inner = HEAD_PAD + head.sheet_uv * (1 - 2 * HEAD_PAD)
    rest = np.stack([0.5 + 0.5 * inner[..., 0], inner[..., 1]], axis=-1)
    corners = np.concatenate([face_corners, rest]).reshape(-1, 2)
    unique, inverse = np.unique(np.round(corners, 7), axis=0, return_inverse=True)
    return unique.astype(np.float32), inverse.reshape(-1, 3).astype(np.int64)
