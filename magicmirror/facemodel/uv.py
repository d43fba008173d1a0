"""UV parameterization of a face mesh (disc with holes): a Tutte embedding with mean-value weights,
outer boundary pinned to a cylindrical projection of the face. Holes (eyes, mouth) are filled with a
virtual fan while solving, so the map is injective (no folded triangles) for a convex boundary."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import trimesh
from scipy.spatial import ConvexHull


def cylindrical(v: np.ndarray) -> np.ndarray:
    """(n, 2) angle about a vertical axis behind the face (scaled to arc length) and height, cm."""
    axis_z = v[:, 2].min() - 0.5 * np.ptp(v[:, 0])
    theta = np.arctan2(v[:, 0], v[:, 2] - axis_z)
    radius = np.median(np.hypot(v[:, 0], v[:, 2] - axis_z))
    return np.column_stack([theta * radius, v[:, 1]])


def boundary_loops(triangles: np.ndarray) -> list[np.ndarray]:
    """Ordered vertex loops of the mesh boundary."""
    mesh = trimesh.Trimesh(np.zeros((int(triangles.max()) + 1, 3)), triangles, process=False)
    edges = mesh.edges[trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)]
    nxt = {int(a): int(b) for a, b in edges}
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, cur = [], start
        while cur not in seen:
            seen.add(cur)
            loop.append(cur)
            cur = nxt[cur]
        loops.append(np.asarray(loop))
    return loops


def _mean_value_weights(v: np.ndarray, tris: np.ndarray, n: int) -> sp.csr_matrix:
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, o = tris[:, k], tris[:, (k + 1) % 3], tris[:, (k + 2) % 3]
        a, b = v[j] - v[i], v[o] - v[i]
        la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        ang = np.arccos(np.clip(np.einsum("ij,ij->i", a, b) / np.maximum(la * lb, 1e-12), -1, 1))
        t = np.tan(ang / 2)
        rows += [i, i]
        cols += [j, o]
        vals += [t / np.maximum(la, 1e-12), t / np.maximum(lb, 1e-12)]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def face_uv(vertices: np.ndarray, triangles: np.ndarray, margin: float = 0.02) -> np.ndarray:
    """(n, 2) float32 per-vertex UV in [margin, 1 - margin], v up, one scale for both axes.

    vertices: (n, 3) cm, model frame; triangles: (f, 3), a disc with holes.
    """
    v = np.asarray(vertices, dtype=np.float64)
    n = len(v)
    loops = boundary_loops(triangles)
    outer = max(loops, key=lambda lp: np.linalg.norm(v[lp] - v[np.roll(lp, 1)], axis=1).sum())
    cyl = cylindrical(v)
    # Pin the outer loop radially onto the convex hull of its cylindrical positions (Tutte needs a
    # convex boundary to guarantee an embedding).
    hull = cyl[outer][ConvexHull(cyl[outer]).vertices]
    centre = cyl[outer].mean(axis=0)
    rel = cyl[outer] - centre
    pinned = np.stack([_ray_hull(centre, np.arctan2(r[1], r[0]), hull) for r in rel])
    # Virtual fan vertices fill the holes so every real vertex is interior to a disc.
    tris = [np.asarray(triangles)]
    pts = [v]
    for k, lp in enumerate(lp for lp in loops if lp is not outer):
        c = n + k
        pts.append(v[lp].mean(axis=0, keepdims=True))
        tris.append(np.column_stack([lp, np.full(len(lp), c), np.roll(lp, -1)]))
    allv, allt = np.concatenate(pts), np.concatenate(tris)
    m = len(allv)
    w = _mean_value_weights(allv, allt, m)
    lap = sp.diags(np.asarray(w.sum(axis=1)).ravel()) - w
    known = np.zeros(m, dtype=bool)
    known[outer] = True
    uv = np.zeros((m, 2))
    uv[outer] = pinned
    free = ~known
    a = lap[free][:, free].tocsc()
    rhs = -(lap[free][:, known] @ uv[known])
    uv[free] = np.column_stack([spla.spsolve(a, rhs[:, d]) for d in range(2)])
    uv = uv[:n]
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    uv = (uv - (lo + hi) / 2) / (hi - lo).max()
    return (0.5 + (1 - 2 * margin) * uv).astype(np.float32)


def _ray_hull(centre: np.ndarray, angle: float, hull: np.ndarray) -> np.ndarray:
    """Where the ray from centre at `angle` leaves the convex polygon `hull` (k, 2)."""
    d = np.array([np.cos(angle), np.sin(angle)])
    best = None
    for p, q in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        e = q - p
        den = d[0] * -e[1] - d[1] * -e[0]
        if abs(den) < 1e-12:
            continue
        rel = p - centre
        s = (rel[0] * -e[1] - rel[1] * -e[0]) / den
        u = (d[0] * rel[1] - d[1] * rel[0]) / den
        if s > 0 and -1e-9 <= u <= 1 + 1e-9 and (best is None or s < best):
            best = s
    return centre + best * d
