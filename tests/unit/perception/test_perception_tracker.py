"""VideoFaceTracker: one landmark inference per frame on a steady face, re-detection when lost."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.perception import VideoFaceTracker

# Two short talking-head clips (LRS3, 224 px, 27 and 41 frames); bench.perception runs all videos.
CLIPS = ("videos/lrs3_spectre_lowres/OzA6jRYjVQs_00004.mp4", "videos/lrs3_spectre_lowres/0Fi83BHQsMA_00002.mp4")


def _motion(seq: list[np.ndarray]) -> float:
    """Mean frame-to-frame landmark motion / inter-ocular distance (mesh points 33-263)."""
    out = []
    for a, b in zip(seq, seq[1:], strict=False):
        iod = np.linalg.norm(b[263, :2] - b[33, :2])
        out.append(np.linalg.norm(b[:, :2] - a[:, :2], axis=1).mean() / iod)
    return float(np.mean(out))


@pytest.mark.parametrize("clip", CLIPS)
def test_keeps_the_face_on_every_frame(landmarker, faces_dir, clip):
    from magicmirror.media import iter_frames

    tracker = VideoFaceTracker(landmarker)
    n = 0
    for _, _, frame in iter_frames(faces_dir / clip):
        faces = tracker.process(frame)
        assert len(faces) == 1, f"lost the face on frame {n}"
        assert faces[0].presence > 0.5
        n += 1
    assert n > 20
    assert tracker.detections_run == 1, "a steady face should be detected once"
    assert tracker.landmark_runs == n, "one landmark inference per frame"


def test_still_face_barely_moves(landmarker, astronaut):
    """A still face under sensor noise (σ = 3 grey levels): motion < 1% of inter-ocular distance."""
    rng = np.random.default_rng(0)
    tracker = VideoFaceTracker(landmarker)
    seq = []
    for _ in range(30):
        noisy = np.clip(astronaut + rng.normal(0, 3, astronaut.shape), 0, 255).astype(np.uint8)
        seq.append(tracker.process(noisy)[0].landmarks)
    assert _motion(seq) < 0.01
    assert tracker.detections_run == 1


def test_follows_a_moving_face_without_redetecting(landmarker, astronaut):
    tracker = VideoFaceTracker(landmarker)
    canvas = np.full((512, 700, 3), 90, np.uint8)
    noses = []
    for step in range(0, 150, 6):
        canvas[:] = 90
        canvas[:, step:step + 512] = astronaut
        noses.append(tracker.process(canvas)[0].landmarks[1, 0])
    assert tracker.detections_run == 1
    np.testing.assert_allclose(np.diff(noses), 6.0, atol=1.5)


def test_redetects_after_the_face_leaves(landmarker, astronaut):
    tracker = VideoFaceTracker(landmarker)
    assert len(tracker.process(astronaut)) == 1
    assert tracker.process(np.zeros_like(astronaut)) == []
    assert tracker.process(np.zeros_like(astronaut)) == []
    runs = tracker.detections_run
    assert runs == 3  # the first frame, then each empty frame looks again
    faces = tracker.process(astronaut)
    assert len(faces) == 1 and tracker.detections_run == runs + 1
    tracker.reset()
    tracker.process(astronaut)
    assert tracker.detections_run == runs + 2


def test_tracks_two_faces_largest_first(landmarker, astronaut):

    small = cv2.resize(astronaut, (300, 300), interpolation=cv2.INTER_AREA)
    canvas = np.full((512, 900, 3), 120, np.uint8)
    canvas[:, :512] = astronaut
    canvas[100:400, 580:880] = small
    tracker = VideoFaceTracker(landmarker, max_faces=2)
    for _ in range(3):
        faces = tracker.process(canvas)
        assert len(faces) == 2
        assert faces[0].landmarks[1, 0] < 512 < faces[1].landmarks[1, 0]
    assert tracker.detections_run == 1


def test_a_second_face_is_searched_for_every_k_frames(landmarker, astronaut):
    """max_faces=2 with one face in view: a search on the first frame, then every search_every
    frames (not on every frame), and a face that enters is found at the next search."""

    canvas = np.full((512, 900, 3), 120, np.uint8)
    canvas[:, :512] = astronaut
    tracker = VideoFaceTracker(landmarker, max_faces=2, search_every=5)
    counts = []
    for i in range(12):
        if i == 7:  # a second face enters
            canvas[100:400, 580:880] = cv2.resize(astronaut, (300, 300), interpolation=cv2.INTER_AREA)
        counts.append(len(tracker.process(canvas)))
    assert tracker.detections_run == 3  # frames 0, 5 and 10
    assert counts == [1] * 10 + [2] * 2  # found at the search on frame 10
    with pytest.raises(ValueError):
        VideoFaceTracker(landmarker, search_every=0)


def test_a_big_face_is_followed_at_half_size_in_frame_pixels(landmarker, astronaut):
    """reduction() is 1 until a face is tracked, 2 for the astronaut upscaled to 1536 px (face and
    eye ROIs of 479 and 132 px, over twice their crops), 1 for the 512-px one (160 and 44 px);
    landmarks from the half-size frame land within 1 % IOD of the full-size ones."""
    from magicmirror.tracking.landmark_sets import interocular

    big = cv2.resize(astronaut, (1536, 1536), interpolation=cv2.INTER_CUBIC)
    full, half = VideoFaceTracker(landmarker), VideoFaceTracker(landmarker)
    assert half.reduction() == 1
    full.process(big)
    half.process(big)
    assert half.reduction() == 2
    b = half.process(cv2.resize(big, (768, 768), interpolation=cv2.INTER_AREA), scale=2.0)[0].landmarks
    a = full.process(big)[0].landmarks
    assert np.abs(a[:, :2] - b[:, :2]).mean() < 0.01 * interocular(a[:, :2])
    small = VideoFaceTracker(landmarker)
    small.process(astronaut)
    assert small.reduction() == 1
