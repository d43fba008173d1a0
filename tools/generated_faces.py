"""Pictures of a generated face for the README's screenshots: the builtin pack's face (an identity
drawn from its modes, any ARKit weights, any head pose), painted in flat colours with Lambert
shading, eyes, brows and lips, on a plain background. Nothing in them comes from a photo, so the
screenshots made from them (tools/readme_screenshots.py) contain no fixture image.

`python -m tools.generated_faces OUT_DIR` writes five views (front, left, right, up, down) as PNG
and a webcam clip (talk.y4m: the head turning while the face smiles, opens its jaw and blinks)."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

from magicmirror.facemodel.library import load_builtin
from magicmirror.translation.landmarks import (
    INNER_LIPS,
    LEFT_BROW,
    LEFT_EYE,
    OUTER_LIPS,
    RIGHT_BROW,
    RIGHT_EYE,
)

SKIN = np.array([224, 178, 150], np.float64)
HAIR = (52, 40, 34)
BACKGROUND = (196, 204, 212)


def _rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """Model -> view rotation: yaw about +Y (the subject turns to their left for +), pitch about +X (up for +)."""
    y, p = np.radians(yaw_deg), np.radians(pitch_deg)
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rx = np.array([[1, 0, 0], [0, np.cos(p), np.sin(p)], [0, -np.sin(p), np.cos(p)]])
    return rx @ ry


def face_image(vertices: np.ndarray, triangles: np.ndarray, yaw: float = 0.0, pitch: float = 0.0,
               size: tuple[int, int] = (640, 480), distance_cm: float = 38.0) -> np.ndarray:
    """(h, w, 3) uint8 RGB picture of the mesh (vertices (n, 3) cm, model frame: +Y up, +Z to the viewer)."""
    w, h = size
    centre = vertices.mean(axis=0)
    v = (vertices - centre) @ _rotation(-yaw, pitch).T  # sign as photo_check measures yaw
    f = 1.1 * w
    z = distance_cm - v[:, 2]                              # depth from the camera
    px = np.stack([w / 2 + f * v[:, 0] / z, h / 2 - f * v[:, 1] / z], axis=1)
    image = np.full((h, w, 3), BACKGROUND, np.uint8)
    _head(image, px, v)
    normals = np.cross(v[triangles[:, 1]] - v[triangles[:, 0]], v[triangles[:, 2]] - v[triangles[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12
    light = np.array([0.25, 0.35, 1.0]) / np.linalg.norm([0.25, 0.35, 1.0])
    for t in np.argsort(-z[triangles].mean(axis=1)):      # far to near (painter's algorithm)
        if normals[t, 2] <= 0:
            continue
        shade = 0.35 + 0.65 * max(0.0, float(normals[t] @ light))
        cv2.fillConvexPoly(image, np.round(px[triangles[t]] * 4).astype(np.int32),
                           tuple(int(c) for c in SKIN * shade), cv2.LINE_AA, shift=2)
    _fringe(image, px)
    _features(image, px)
    return image


def _head(image: np.ndarray, px: np.ndarray, v: np.ndarray) -> None:
    """Hair and neck behind the face, so it sits in a head as a detector expects."""
    lo, hi = px.min(axis=0), px.max(axis=0)
    cx, wid, top = (lo[0] + hi[0]) / 2, hi[0] - lo[0], lo[1]
    height = hi[1] - lo[1]
    cv2.rectangle(image, (int(cx - 0.36 * wid), int(hi[1] - 0.3 * height)),
                  (int(cx + 0.36 * wid), int(hi[1] + 0.35 * height)), tuple(int(c) for c in SKIN * 0.8), -1)
    cv2.ellipse(image, (int(cx), int(hi[1] + 0.75 * height)), (int(1.2 * wid), int(0.45 * height)), 0, 180, 360,
                (60, 90, 140), -1)  # shoulders in a blue top
    cv2.ellipse(image, (int(cx), int(top + 0.45 * height)), (int(0.6 * wid), int(0.68 * height)), 0, 180, 360, HAIR, -1)
    cv2.ellipse(image, (int(cx), int(top + 0.45 * height)), (int(0.6 * wid), int(0.3 * height)), 0, 0, 180, HAIR, -1)


def _fringe(image: np.ndarray, px: np.ndarray) -> None:
    """Hair over the top of the forehead, down to a hairline that dips at the temples: the face
    mesh reaches higher than a hairline, and a photo shows hair there, not a bald brow."""
    lo, hi = px.min(axis=0), px.max(axis=0)
    cx, wid, top, height = (lo[0] + hi[0]) / 2, hi[0] - lo[0], lo[1], hi[1] - lo[1]
    ys, xs = np.mgrid[0:image.shape[0], 0:image.shape[1]]
    across = np.clip((xs - cx) / (0.5 * wid), -1.0, 1.0)
    hairline = top + height * (0.08 + 0.10 * across ** 2)
    inside_head = ((xs - cx) / (0.6 * wid)) ** 2 + ((ys - top - 0.45 * height) / (0.68 * height)) ** 2 <= 1.0
    image[inside_head & (ys < hairline)] = HAIR


def _poly(px: np.ndarray, ring: tuple[int, ...]) -> np.ndarray:
    return np.round(px[list(ring)] * 4).astype(np.int32)


def _features(image: np.ndarray, px: np.ndarray) -> None:
    for eye in (LEFT_EYE, RIGHT_EYE):
        ring = _poly(px, eye)
        cv2.fillPoly(image, [ring], (245, 245, 240), cv2.LINE_AA, shift=2)
        centre = px[list(eye)].mean(axis=0)
        opening = np.ptp(px[list(eye)][:, 1])
        if opening > 2.5:  # a closed eye shows its lid only
            mask = np.zeros(image.shape[:2], np.uint8)
            cv2.fillPoly(mask, [ring], 255, shift=2)
            iris = np.zeros_like(image)
            radius = max(2, int(0.42 * np.ptp(px[list(eye)][:, 0]) / 1.6))
            cv2.circle(iris, tuple(int(c) for c in centre), radius, (70, 95, 60), -1, cv2.LINE_AA)
            cv2.circle(iris, tuple(int(c) for c in centre), max(1, radius // 2), (15, 15, 15), -1, cv2.LINE_AA)
            inside = (mask > 0) & iris.any(axis=2)
            image[inside] = iris[inside]
        cv2.polylines(image, [ring], True, (60, 40, 35), 2, cv2.LINE_AA, shift=2)
    for brow in (LEFT_BROW, RIGHT_BROW):
        cv2.fillPoly(image, [_poly(px, brow)], HAIR, cv2.LINE_AA, shift=2)
    cv2.fillPoly(image, [_poly(px, OUTER_LIPS)], (176, 72, 78), cv2.LINE_AA, shift=2)
    cv2.fillPoly(image, [_poly(px, INNER_LIPS)], (70, 20, 28), cv2.LINE_AA, shift=2)


def generated_face(seed: int = 3):
    """(face model, (n, 3) cm neutral of an identity drawn from the pack's modes)."""
    pack = load_builtin()
    beta = np.random.default_rng(seed).normal(0, 0.8, pack.identity_modes.shape[0])
    return pack, pack.shape(identity=beta)


VIEWS = {"front": (0, 0), "left": (25, 0), "right": (-25, 0), "up": (0, 14), "down": (0, -14)}


def main(argv: list[str]) -> int:
    out = Path(argv[0] if argv else "var/generated-faces")
    out.mkdir(parents=True, exist_ok=True)
    pack, b0 = generated_face()
    for name, (yaw, pitch) in VIEWS.items():
        rgb = face_image(b0, pack.triangles, yaw, pitch, size=(720, 720))
        cv2.imwrite(str(out / f"{name}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    write_talk_clip(pack, b0, out / "talk.y4m")
    print(f"-> {out}")
    return 0


def write_talk_clip(pack, b0: np.ndarray, path: Path, frames: int = 150, fps: int = 30) -> None:
    """A webcam clip (y4m, 640x480): the head turns a little while the face smiles, opens and blinks."""
    names = list(pack.expression_names)
    modes = pack.expression_modes

    def weight(name: str) -> np.ndarray:
        return modes[names.index(name)] if name in names else np.zeros_like(b0)

    with path.open("wb") as f:
        f.write(f"YUV4MPEG2 W640 H480 F{fps}:1 Ip A1:1 C420jpeg\n".encode())
        for k in range(frames):
            t = k / fps
            shape = (b0 + max(0.0, np.sin(t * 1.7)) * 0.8 * (weight("mouthSmile_L") + weight("mouthSmile_R"))
                     + max(0.0, np.sin(t * 2.3 + 1)) * 0.6 * weight("jawOpen")
                     + (1.0 if (k % 75) in (40, 41, 42) else 0.0) * (weight("eyeBlink_L") + weight("eyeBlink_R")))
            rgb = face_image(shape, pack.triangles, 12 * np.sin(t * 0.9), 5 * np.sin(t * 0.6))
            f.write(b"FRAME\n" + cv2.cvtColor(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), cv2.COLOR_BGR2YUV_I420).tobytes())


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
