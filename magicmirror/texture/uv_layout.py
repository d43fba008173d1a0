"""UV layout of the mesh: keep the pack's UVs when they are good, else parameterize with xatlas.

UVs are (n_uv, 2) in [0, 1] with v up (the pack convention); texel (x, y) of an S x S texture
covers u in [x/S, (x+1)/S] and v in [1 - (y+1)/S, 1 - y/S], so image row 0 is v = 1.
The mesh's vertex list is never changed: a layout is (uv, triangle_uv), with triangle_uv (f, 3)
indexing uv per triangle corner, so one vertex may own several UVs along chart seams.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from magicmirror.texture.raster import coverage_count

_CHECK_SIZE = 512
MAX_OVERLAP = 0.005     # share of covered texels drawn by two triangles
MAX_STRETCH = 6.0       # 95th / 5th percentile of the per-triangle linear scale 3D -> UV (ICT face: 4.0)


@dataclass(frozen=True)
class UVLayout:
    """uv (n_uv, 2) float32 in [0, 1], v up; triangle_uv (f, 3) int32; source "pack" or "xatlas";
    overlap and stretch as measured by uv_quality."""

    uv: np.ndarray
    triangle_uv: np.ndarray
    source: str
    overlap: float
    stretch: float


def uv_to_pixels(uv: np.ndarray, size: int) -> np.ndarray:
    """(..., 2) UV (v up) -> (..., 2) texel coordinates (x right, y down) of a size x size map."""
    return np.stack([uv[..., 0] * size, (1.0 - uv[..., 1]) * size], axis=-1)


def uv_quality(vertices: np.ndarray, triangles: np.ndarray, uv: np.ndarray,
               triangle_uv: np.ndarray) -> tuple[float, float, bool]:
    """(overlap share, stretch ratio, inside [0, 1]) of a layout; see MAX_OVERLAP, MAX_STRETCH."""
    used = uv[np.unique(triangle_uv)]
    inside = bool(np.all(used >= -1e-6) and np.all(used <= 1 + 1e-6))
    p = vertices[triangles]
    area3 = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    q = uv[triangle_uv]
    e1, e2 = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    area2 = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    if area2.sum() > 1.0 + MAX_OVERLAP:
        overlap = float(area2.sum() - 1.0)  # more area than the unit square holds: overlapping for sure
    else:
        count = coverage_count(uv_to_pixels(uv, _CHECK_SIZE), triangle_uv, _CHECK_SIZE, _CHECK_SIZE)
        overlap = float((count > 1).sum() / max(int((count > 0).sum()), 1))
    ok = (area3 > 1e-12) & (area2 > 1e-12)
    if ok.sum() < max(1, 0.9 * len(triangles)):
        return overlap, np.inf, inside
    scale = np.sqrt(area2[ok] / area3[ok])
    lo, hi = np.percentile(scale, [5, 95])
    return overlap, float(hi / lo), inside


def xatlas_layout(vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A fresh xatlas parameterization: (uv (n_uv, 2) v up, triangle_uv (f, 3)), triangle order kept."""
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(np.ascontiguousarray(vertices, np.float32), np.ascontiguousarray(triangles, np.uint32))
    pack = xatlas.PackOptions()
    pack.padding = 2
    pack.resolution = 1024
    atlas.generate(pack_options=pack)
    _vmap, indices, uvs = atlas[0]
    # xatlas's UVs have v down (image rows); flip to the pack convention.
    uv = np.stack([uvs[:, 0], 1.0 - uvs[:, 1]], axis=1).astype(np.float32)
    return uv, indices.astype(np.int32)


def choose_layout(vertices: np.ndarray, triangles: np.ndarray, uv: np.ndarray | None,
                  triangle_uv: np.ndarray | None) -> UVLayout:
    """The pack's layout when it has no overlaps, lies in [0, 1] and is not badly stretched, else xatlas."""
    if uv is not None and triangle_uv is not None and triangle_uv.shape == triangles.shape:
        uv = np.asarray(uv, np.float32)
        overlap, stretch, inside = uv_quality(vertices, triangles, uv, triangle_uv)
        if inside and overlap <= MAX_OVERLAP and stretch <= MAX_STRETCH:
            return UVLayout(uv, np.asarray(triangle_uv, np.int32), "pack", overlap, stretch)
    new_uv, new_tri = xatlas_layout(vertices, triangles)
    overlap, stretch, _ = uv_quality(vertices, triangles, new_uv, new_tri)
    return UVLayout(new_uv, new_tri, "xatlas", overlap, stretch)
