"""The video job's preview: H.264 yuv420p with faststart, and the rendered head turns with the driver's."""

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from magicmirror.facemodel import load_builtin
from magicmirror.offline.preview import moov_before_mdat, posed_frames, probe_video, write_preview

FRONTAL = np.diag([1.0, -1.0, -1.0])


def test_frontal_pose_leaves_the_mesh_and_a_turn_rotates_it():
    face = load_builtin()
    v = np.repeat(face.neutral[None].astype(np.float64), 2, axis=0)
    yaw = Rotation.from_euler("y", 30, degrees=True).as_matrix()
    posed = posed_frames(v, np.stack([FRONTAL, FRONTAL @ yaw]))
    np.testing.assert_allclose(posed[0], v[0], atol=1e-9)
    centre = 0.5 * (v[0].min(0) + v[0].max(0))
    np.testing.assert_allclose(posed[1] - centre, (v[1] - centre) @ yaw.T, atol=1e-9)


def test_preview_is_h264_faststart_and_the_rendered_head_turns(tmp_path):
    face = load_builtin()
    n = 12
    vertices = np.repeat(face.neutral[None].astype(np.float32), n, axis=0)
    turns = Rotation.from_euler("y", np.linspace(0, 40, n)[:, None], degrees=True).as_matrix()
    video = [np.full((240, 320, 3), 90, np.uint8)] * n
    grey = np.full((8, 8, 3), 200, np.uint8)
    path = tmp_path / "preview.mp4"
    written = write_preview(path, video, vertices, FRONTAL @ turns, 25.0, face.triangles,
                            (grey, face.uv, face.triangle_uv), height=240)
    assert written == n
    assert probe_video(path) == ("h264", "yuv420p")
    assert moov_before_mdat(path.read_bytes())
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(bgr[:, 320:])  # the rendered half
    assert len(frames) == n

    def head(img):
        mask = np.abs(img.astype(int) - (48, 40, 40)).sum(axis=2) > 40  # not the background (BGR)
        return mask, np.nonzero(mask)[1].mean()

    (first, x0), (last, x1) = head(frames[0]), head(frames[-1])
    assert abs(x1 - x0) > 5  # the face turned: its pixels moved sideways
    for mask in (first, last):  # the whole head in view: nothing touches the frame's edges
        assert not (mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())
