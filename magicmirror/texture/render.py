"""A small numpy renderer for previews and tests: z-buffer rasterization, perspective-correct
texture lookup, optional Lambert shading with the light at the camera."""

from __future__ import annotations

import cv2
import numpy as np

from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture.projection import vertex_normals
from magicmirror.texture.raster import rasterize
from magicmirror.texture.uv_layout import uv_to_pixels

BACKGROUND = (40, 40, 48)
RENDER_YAWS = {"front": 0.0, "left": 40.0, "right": -40.0}  # left = the subject's left side


def orbit_camera(vertices: np.ndarray, yaw_deg: float, size: int = 512, pitch_deg: float = 0.0,
                 fill: float = 1.3) -> ViewCamera:
    """A square camera looking at the mesh's bounding-box centre from yaw (about +Y, positive
    towards the subject's left, +X) and pitch (positive from above), framing it to `fill`."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre, radius = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
    yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
    direction = np.array([np.sin(yaw) * np.cos(pitch), np.sin(pitch), np.cos(yaw) * np.cos(pitch)])
    distance = 4.0 * radius
    eye = centre + distance * direction
    z_axis = -direction
    y_axis = np.array([0.0, -1.0, 0.0])
    y_axis = y_axis - z_axis * (y_axis @ z_axis)
    y_axis /= np.linalg.norm(y_axis)
    x_axis = np.cross(y_axis, z_axis)
    R = np.stack([x_axis, y_axis, z_axis])
    focal = fill * 0.5 * size * distance / radius
    K = np.array([[focal, 0, size / 2], [0, focal, size / 2], [0, 0, 1.0]])
    return ViewCamera(K, R, -R @ eye, size, size)


def render(vertices: np.ndarray, triangles: np.ndarray, uv: np.ndarray, triangle_uv: np.ndarray,
           texture: np.ndarray, camera: ViewCamera, shading: bool = True,
           background=BACKGROUND) -> tuple[np.ndarray, np.ndarray]:
    """((h, w, 3) uint8 RGB image, (h, w) bool mask of mesh pixels) of the textured mesh.

    vertices (n, 3) cm model frame; uv (n_uv, 2) v up with triangle_uv (f, 3); texture (S, S, 3) uint8.
    """
    vertices = np.asarray(vertices, np.float64)
    triangles = np.asarray(triangles, np.int64)
    pix, z = camera.project(vertices)
    front = (z[triangles] > 1e-6).all(axis=1)
    tri_ids = np.flatnonzero(front)
    raster = rasterize(pix, triangles[tri_ids], camera.width, camera.height, depth=z)
    mask = raster.mask
    tri = tri_ids[raster.triangle[mask]]
    bary = raster.barycentric[mask].astype(np.float64) / z[triangles[tri]]
    bary /= bary.sum(axis=1, keepdims=True)
    tex_px = uv_to_pixels(np.einsum("kc,kcd->kd", bary, uv[triangle_uv[tri]]), texture.shape[0]) - 0.5
    maps = np.full((camera.height, camera.width, 2), -1.0, np.float32)
    maps[mask] = tex_px
    colour = cv2.remap(texture, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
    if shading:
        normals = np.einsum("kc,kcd->kd", bary, vertex_normals(vertices, triangles)[triangles[tri]])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        points = np.einsum("kc,kcd->kd", bary, vertices[triangles[tri]])
        lambert = np.clip(np.einsum("kd,kd->k", normals, camera.view_direction(points)), 0.0, 1.0)
        colour[mask] *= (0.45 + 0.55 * lambert)[:, None]
    out = np.empty((camera.height, camera.width, 3), np.uint8)
    out[:] = background
    out[mask] = np.clip(colour[mask], 0, 255).astype(np.uint8)
    return out, mask
