"""A generated person for tests and figures: the builtin face painted in UV space (skin, blush, lips,
brows, eyes, a hair line), lit if asked, and photographed by the package's renderer from orbit
cameras over a wall, with the exact person mask. Nothing here comes from a photo."""

from __future__ import annotations

import cv2
import numpy as np

from magicmirror.reconstruction.camera import ViewCamera
from magicmirror.texture.lineart import BROWS, CONTOURS, landmark_uv
from magicmirror.texture.projection import texel_surface
from magicmirror.texture.render import orbit_camera, render
from magicmirror.texture.uv_layout import UVLayout, uv_to_pixels

SKIN, BLUSH, LIPS, BROW, EYE_WHITE, IRIS, HAIR = ((226, 176, 146), (222, 128, 116), (176, 72, 78), (72, 48, 38),
                                                 (238, 234, 228), (70, 92, 60), (64, 42, 32))
WALL = (236, 222, 150)  # a yellow wall: any of it on the skin is easy to see
CHEEKS = (50, 280)      # landmark at each cheek's centre
LIP_CHAINS, EYE_CHAINS = (4, 5), ((0, 2), (1, 3))  # indices into CONTOURS: lip outlines, eyes' upper + lower lids
IRIS_CENTRES = ((159, 145), (386, 374))  # upper and lower lid midpoints of each eye


def painted_face(vertices: np.ndarray, triangles: np.ndarray, layout: UVLayout, landmarks: np.ndarray,
                 size: int = 512, seed: int = 0) -> np.ndarray:
    """(size, size, 3) uint8 RGB texture of a made-up face; landmarks (468, 3) cm on the mesh."""
    rng = np.random.default_rng(seed)
    ids = sorted({i for chain, _, _ in CONTOURS for i in chain} | {i for b in BROWS for c in b for i in c}
                 | set(CHEEKS) | {i for pair in IRIS_CENTRES for i in pair} | {10})
    px = dict(zip(ids, uv_to_pixels(landmark_uv(landmarks[ids], vertices, triangles, layout), size) - 0.5,
                  strict=True))
    noise = cv2.GaussianBlur(rng.standard_normal((size, size)).astype(np.float32), (0, 0), size / 60)
    img = np.asarray(SKIN, np.float32) * (1.0 + 0.03 * noise / max(float(noise.std()), 1e-6))[..., None]
    hair = np.zeros((size, size), np.float32)
    hair[: max(1, int(px[10][1] - 0.01 * size))] = 1.0  # above the forehead's top landmark
    layers = [(hair, HAIR, 1.0)]
    for cheek in CHEEKS:
        blob = np.zeros((size, size), np.float32)
        cv2.circle(blob, tuple(int(v) for v in px[cheek]), max(2, size // 14), 1.0, -1)
        layers.append((cv2.GaussianBlur(blob, (0, 0), size / 40), BLUSH, 0.45))
    layers.append((_polygon(size, [px[i] for i in CONTOURS[LIP_CHAINS[0]][0]]
                            + [px[i] for i in CONTOURS[LIP_CHAINS[1]][0][::-1]]), LIPS, 1.0))
    for lower, upper in BROWS:
        layers.append((_polygon(size, [px[i] for i in (*lower, *upper[::-1])]), BROW, 1.0))
    for (top, bottom), (up, down) in zip(EYE_CHAINS, IRIS_CENTRES, strict=True):
        eye = _polygon(size, [px[i] for i in CONTOURS[top][0]] + [px[i] for i in CONTOURS[bottom][0][::-1]])
        layers.append((eye, EYE_WHITE, 1.0))
        iris = np.zeros((size, size), np.float32)
        centre = 0.5 * (np.asarray(px[up]) + np.asarray(px[down]))
        cv2.circle(iris, tuple(int(v) for v in centre), max(1, int(0.45 * np.linalg.norm(px[up] - px[down]))), 1.0, -1)
        layers.append((iris * eye, IRIS, 1.0))
    for alpha, colour, strength in layers:
        a = (alpha * strength)[..., None]
        img = img * (1.0 - a) + np.asarray(colour, np.float32) * a
    return np.clip(img, 0, 255).astype(np.uint8)


def _polygon(size: int, points) -> np.ndarray:
    mask = np.zeros((size, size), np.uint8)
    cv2.fillPoly(mask, [np.round(np.asarray(points) * 16).astype(np.int32)], 255, cv2.LINE_AA, 4)
    return mask.astype(np.float32) / 255.0


def lit_texture(texture: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, layout: UVLayout,
                light: np.ndarray, ambient: float = 0.35) -> np.ndarray:
    """The texture with Lambert shading of a fixed light direction (3,) (model frame) baked in: what
    photos under that light record, from any view."""
    size = texture.shape[0]
    surface = texel_surface(vertices, triangles, layout, size)
    lam = np.clip(surface.normals @ (np.asarray(light, float) / np.linalg.norm(light)), 0.0, 1.0)
    shade = surface.to_image((ambient + (1.0 - ambient) * lam).astype(np.float32), fill=1.0)
    return np.clip(texture * shade[..., None], 0, 255).astype(np.uint8)


def photograph(vertices: np.ndarray, triangles: np.ndarray, layout: UVLayout, texture: np.ndarray,
               yaws: tuple[float, ...], size: int = 384,
               background=WALL) -> tuple[list[np.ndarray], list[ViewCamera], list[np.ndarray]]:
    """(images (size, size, 3) uint8, cameras, person masks (size, size) float32 in {0, 1}) of the
    textured mesh from orbit cameras at the yaws (degrees, + towards the subject's left)."""
    images, cameras, masks = [], [], []
    for yaw in yaws:
        camera = orbit_camera(vertices, yaw, size=size)
        image, mask = render(vertices, triangles, layout.uv, layout.triangle_uv, texture, camera,
                             shading=False, background=background)
        images.append(image)
        cameras.append(camera)
        masks.append(mask.astype(np.float32))
    return images, cameras, masks


def nudged(camera: ViewCamera, pixels: float) -> ViewCamera:
    """The camera with its principal point moved by `pixels` in x: a registration error of that size."""
    K = camera.K.copy()
    K[0, 2] += pixels
    return ViewCamera(K, camera.R, camera.t, camera.width, camera.height)
