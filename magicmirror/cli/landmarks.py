"""`magicmirror landmarks INPUT --json OUT.json [--overlay OUT.png|OUT.mp4]`: faces, 468 landmarks
and head pose for every face in an image or every frame of a video.

JSON: {"width", "height", "frames": [{"index", "faces": [{"score", "bbox": [x0, y0, x1, y1],
"landmarks": [[x, y, z] × 468], "pose": {"rotation": [3 × 3], "translation": [3]}}]}]}; a single
image is one frame. Pixels and pose follow docs/conventions.md; the pose is against the builtin face
model's canonical shape (cm) with a default camera (focal length = the longer image side).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from magicmirror.errors import InputError
from magicmirror.frames import default_camera
from magicmirror.settings import get_settings

IMAGE_OVERLAYS = (".png", ".jpg", ".jpeg")
VIDEO_OVERLAYS = (".mp4",)


def face_record(face, canonical: np.ndarray, K: np.ndarray) -> dict:
    """One Face -> the JSON face object (landmarks to 0.01 px, pose to 1e-6)."""
    from magicmirror.perception.pose import head_pose

    R, t = head_pose(face.landmarks, canonical, K)
    return {
        "score": round(float(face.score), 4),
        "bbox": [round(float(v), 2) for v in face.bbox],
        "landmarks": np.round(face.landmarks.astype(np.float64), 2).tolist(),
        "pose": {"rotation": np.round(R, 6).tolist(), "translation": np.round(t, 4).tolist()},
    }


def _check_overlay(path: Path | None, kind: str) -> None:
    if path is None:
        return
    allowed = IMAGE_OVERLAYS if kind == "image" else VIDEO_OVERLAYS
    if path.suffix.lower() not in allowed:
        raise InputError(f"--overlay {path}: for an {kind} input it must end in {' or '.join(allowed)}")
    if not path.parent.is_dir():
        raise InputError(f"--overlay {path}: folder {path.parent} does not exist")


def _image_frames(path: Path, landmarker, canonical, overlay: Path | None) -> tuple[int, int, list]:
    from magicmirror.media import draw_faces, read_image
    image = read_image(path, max_pixels=get_settings().max_photo_pixels)
    h, w = image.shape[:2]
    faces = landmarker.detect(image)
    K = default_camera(w, h, focal=max(w, h))  # the longer side: portrait photos too
    if overlay is not None:
        bgr = cv2.cvtColor(draw_faces(image, faces), cv2.COLOR_RGB2BGR)
        if not cv2.imwrite(str(overlay), bgr):
            raise InputError(f"--overlay {overlay}: cannot be written")
    return w, h, [{"index": 0, "faces": [face_record(f, canonical, K) for f in faces]}]


def _video_frames(path: Path, landmarker, canonical, overlay: Path | None,
                  max_faces: int, search_every: int) -> tuple[int, int, list]:
    from magicmirror.media import draw_faces, iter_frames, open_video
    from magicmirror.perception import VideoFaceTracker

    info = open_video(path)
    K = default_camera(info.width, info.height, focal=max(info.width, info.height))
    tracker = VideoFaceTracker(landmarker, max_faces=max_faces, search_every=search_every)
    writer = None
    if overlay is not None:
        fourcc = cv2.VideoWriter_fourcc(*"mp4v")
        writer = cv2.VideoWriter(str(overlay), fourcc, info.fps or 25.0, (info.width, info.height))
        if not writer.isOpened():
            raise InputError(f"--overlay {overlay}: cannot be written")
    frames = []
    try:
        for index, _, rgb in iter_frames(path):
            faces = tracker.process(rgb)
            frames.append({"index": index, "faces": [face_record(f, canonical, K) for f in faces]})
            if writer is not None:
                writer.write(cv2.cvtColor(draw_faces(rgb, faces), cv2.COLOR_RGB2BGR))
    finally:
        if writer is not None:
            writer.release()
    return info.width, info.height, frames


def run(args) -> int:
    from magicmirror.facemodel.library import load_builtin
    from magicmirror.media import media_kind
    from magicmirror.perception import create_landmarker

    source = Path(args.input)
    out = Path(args.json)
    overlay = Path(args.overlay) if args.overlay else None
    if not out.parent.is_dir():
        raise InputError(f"--json {out}: folder {out.parent} does not exist")
    if args.max_faces < 1:
        raise InputError(f"--max-faces {args.max_faces}: must be at least 1")
    if args.search_every < 1:
        raise InputError(f"--search-every {args.search_every}: must be at least 1")
    kind = media_kind(source)
    _check_overlay(overlay, kind)
    landmarker = create_landmarker(get_settings().model_dir, threads=args.threads, eyes=args.refine_eyes)
    model = load_builtin()
    canonical = model.landmark_vertices(model.neutral).astype(np.float64)
    if kind == "image":
        w, h, frames = _image_frames(source, landmarker, canonical, overlay)
    else:
        w, h, frames = _video_frames(source, landmarker, canonical, overlay, args.max_faces, args.search_every)
    try:
        out.write_text(json.dumps({"width": w, "height": h, "frames": frames}, separators=(",", ":")))
    except OSError as exc:
        raise InputError(f"--json {out}: cannot be written ({exc.strerror})") from None
    n_faces = sum(len(f["faces"]) for f in frames)
    print(f"{source}: {len(frames)} frame(s), {n_faces} face(s) -> {out}"
          + (f", overlay {overlay}" if overlay else ""))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("landmarks", help="faces, 468 landmarks and head pose in an image or video",
                              description=__doc__)
    p.add_argument("input", help="an image (PNG, JPEG, ...) or a video (MP4, ...)")
    p.add_argument("--json", required=True, metavar="OUT.json", help="where to write the results")
    p.add_argument("--overlay", metavar="OUT.png|OUT.mp4", help="also draw the landmarks: .png/.jpg for an "
                   "image, .mp4 for a video")
    p.add_argument("--max-faces", type=int, default=4,
                   help="faces to follow in a video (default 4; every face is reported for an image)")
    p.add_argument("--search-every", type=int, default=30, metavar="K",
                   help="in a video, look for new faces every K frames while at least one is tracked "
                        "(default 30, a second at 30 fps; every frame while none is)")
    p.add_argument("--refine-eyes", action="store_true",
                   help="re-draw the eyelids of a video's faces with the iris model (about 1.2 ms a face "
                        "a frame; MediaPipe's refine_landmarks)")
    p.add_argument("--threads", type=int, default=1, help="inference threads per model (default 1)")
    p.set_defaults(func=run)
