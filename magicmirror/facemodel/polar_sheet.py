"""A surface grown from a closed vertex loop to a pole: rings of rays swept from the loop's
directions (seen from a centre) to the direction opposite `forward`, each ray ending on a given
radius function. The head (from the face's outline), the eye sockets and the mouth cavity (from the
face's holes) are all such sheets, so each joins its loop exactly, vertex for vertex.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Sheet:
    """vertices (m, 3) cm, the new vertices only (rings 1..R-1 by azimuth, then the pole);
    triangles (f, 3) into [loop vertices' own indices, then base + new vertex number]; uv (f, 3, 2)
    per corner, u = azimuth / 2 pi, v = ring fraction (0 at the loop, 1 at the pole);
    grid (R + 1, N + 1, 3): row 0 the loop resampled at the ring azimuths, rows 1..R-1 the rings,
    row R the pole (column N repeats column 0), for mapping (u, v) back to the surface."""

    vertices: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray
    grid: np.ndarray


def _frame(forward: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = forward / np.linalg.norm(forward)
    helper = np.array([0.0, 1.0, 0.0]) if abs(f[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(helper, f)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(f, e1), f


def _zip(a_param: np.ndarray, b_param: np.ndarray) -> list[tuple[str, int, str, int, str, int]]:
    """Triangles of the strip between loop a and ring b, both closed and parametrized 0..1 in the
    same direction: a merge walk; corners named ("a" | "b", index), indices wrap."""
    tris: list = []
    i = j = 0
    na, nb = len(a_param), len(b_param)
    while i < na or j < nb:
        next_a = a_param[i + 1] if i + 1 < na else 1.0
        next_b = b_param[j + 1] if j + 1 < nb else 1.0
        if j >= nb or (i < na and next_a <= next_b):
            tris.append(("a", i, "a", i + 1, "b", j))
            i += 1
        else:
            tris.append(("a", i, "b", j + 1, "b", j))
            j += 1
    return tris


def grow_sheet(loop_points: np.ndarray, loop_index: np.ndarray, base: int, centre: np.ndarray,
               forward: np.ndarray, radius: Callable[[np.ndarray], np.ndarray], n_azimuth: int,
               n_rings: int, blend: float = 0.2) -> Sheet:
    """The sheet from a loop (L, 3) cm, in loop order (its vertex indices loop_index (L,)) to the
    pole behind `centre` along -forward. radius((m, 3) unit directions) -> (m,) cm from centre.
    Ring vertices sit at equal arc-length steps along the loop, each swept from its own direction.
    The gap between the loop and the radius surface is blended out over the first `blend` of the
    sweep. Triangles wind like the loop's order seen from +forward; the caller flips them to match."""
    e1, e2, f = _frame(np.asarray(forward, np.float64))
    closed_pts = np.concatenate([loop_points, loop_points[:1]])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed_pts, axis=0), axis=1))])
    if arc[-1] <= 0 or np.any(np.diff(arc) <= 0):
        raise ValueError("loop has repeated points")
    closed = arc / arc[-1]  # the loop's parameter: arc length, 0 at vertex 0, 1 back at it
    u = np.arange(n_azimuth) / n_azimuth
    ring_pts = np.stack([np.interp(u, closed, closed_pts[:, c]) for c in range(3)], axis=1)
    d_ring = ring_pts - centre
    d_ring /= np.linalg.norm(d_ring, axis=1, keepdims=True)
    a0 = np.arccos(np.clip(d_ring @ f, -1.0, 1.0))
    b0 = np.arctan2(d_ring @ e2, d_ring @ e1)
    offset = ring_pts - (centre + radius(d_ring)[:, None] * d_ring)
    t = np.arange(1, n_rings) / n_rings
    alpha_k = a0[None] + (np.pi - a0[None]) * t[:, None]  # (R-1, N)
    dirs = (np.cos(alpha_k)[..., None] * f + np.sin(alpha_k)[..., None]
            * (np.cos(b0)[None, :, None] * e1 + np.sin(b0)[None, :, None] * e2))
    r = radius(dirs.reshape(-1, 3)).reshape(dirs.shape[:2])
    w = np.clip(1.0 - t / blend, 0.0, 1.0) ** 2
    rings = centre + r[..., None] * dirs + w[:, None, None] * offset[None]
    pole = centre - radius(-f[None])[0] * f
    vertices = np.concatenate([rings.reshape(-1, 3), pole[None]])
    grid = np.concatenate([ring_pts[None], rings, np.repeat(pole[None, None], n_azimuth, axis=1)])
    grid = np.concatenate([grid, grid[:, :1]], axis=1)
    tris, uvs = _sheet_triangles(loop_index, closed, base, n_azimuth, n_rings)
    return Sheet(vertices, tris, uvs, grid)


def _sheet_triangles(loop_index: np.ndarray, loop_param: np.ndarray, base: int, n: int, rings: int):
    """(f, 3) triangles and (f, 3, 2) corner uvs of the loop strip, the ring quads and the pole fan."""
    n_loop = len(loop_index)

    def ring_vertex(k: int, i: int) -> int:
        return base + (k - 1) * n + (i % n)

    tris, uvs = [], []
    for corners in _zip(loop_param[:-1], np.arange(n) / n):
        tri, uv = [], []
        for which, idx in zip(corners[0::2], corners[1::2], strict=True):
            if which == "a":
                tri.append(int(loop_index[idx % n_loop]))
                uv.append((loop_param[idx], 0.0))
            else:
                tri.append(ring_vertex(1, idx))
                uv.append((idx / n, 1.0 / rings))
        tris.append(tri)
        uvs.append(uv)
    strip_tris, strip_uvs = np.asarray(tris, np.int64).reshape(-1, 3), np.asarray(uvs, np.float64).reshape(-1, 3, 2)
    # the ring quads (two triangles each, ring k to k + 1) and the pole fan, ring by ring
    i, k = np.arange(n), np.arange(1, rings - 1)[:, None]
    a, b = base + (k - 1) * n + i, base + (k - 1) * n + (i + 1) % n
    c, e = base + k * n + (i + 1) % n, base + k * n + i
    ua, ub = np.broadcast_to(i / n, a.shape), np.broadcast_to((i + 1) / n, a.shape)
    va, vb = np.broadcast_to(k / rings, a.shape), np.broadcast_to((k + 1) / rings, a.shape)
    quad_tris = np.stack([np.stack([a, b, c], -1), np.stack([a, c, e], -1)], axis=2).reshape(-1, 3)
    pa, pb, pc = np.stack([ua, va], -1), np.stack([ub, va], -1), np.stack([ub, vb], -1)
    quad_uvs = np.stack([np.stack([pa, pb, pc], -2), np.stack([pa, pc, np.stack([ua, vb], -1)], -2)], axis=2)
    pole = base + (rings - 1) * n
    last = base + (rings - 2) * n
    fan_tris = np.stack([last + i, last + (i + 1) % n, np.full(n, pole)], -1)
    v_last = np.full(n, (rings - 1) / rings)
    fan_uvs = np.stack([np.stack([i / n, v_last], -1), np.stack([(i + 1) / n, v_last], -1),
                        np.stack([(i + 0.5) / n, np.ones(n)], -1)], axis=1)
    return (np.concatenate([strip_tris, quad_tris, fan_tris]).astype(np.int64),
            np.concatenate([strip_uvs, quad_uvs.reshape(-1, 3, 2), fan_uvs]))
