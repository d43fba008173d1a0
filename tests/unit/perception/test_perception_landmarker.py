"""FaceLandmarker on real photos: points on the face, all faces largest first, none on no face."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

# Hand-measured on skimage's astronaut: an ellipse around the face from hairline to chin, ear to ear
# (centre, semi-axes in pixels), and the pupils.
ASTRONAUT_FACE = ((224.0, 122.0), (56.0, 70.0))
ASTRONAUT_PUPILS = ((203.0, 100.0), (247.0, 103.0))


def _eye_centre(landmarks, corners):
    return landmarks[list(corners), :2].mean(axis=0)


def test_astronaut_landmarks_lie_on_the_face(landmarker, astronaut):
    faces = landmarker.detect(astronaut)
    assert len(faces) == 1
    face = faces[0]
    lm = face.landmarks
    assert lm.shape == (468, 3) and lm.dtype == np.float32
    (cx, cy), (ax, ay) = ASTRONAUT_FACE
    r = np.hypot((lm[:, 0] - cx) / ax, (lm[:, 1] - cy) / ay)
    assert r.max() < 1.0, "a landmark lies outside the face"
    assert np.ptp(lm[:, 0]) > 1.4 * ax and np.ptp(lm[:, 1]) > 1.4 * ay, "points collapsed"
    for corners, pupil in zip(((33, 133), (362, 263)), ASTRONAUT_PUPILS, strict=True):
        assert np.linalg.norm(_eye_centre(lm, corners) - pupil) < 6.0
    assert lm[1, 2] < lm[234, 2] and lm[1, 2] < lm[454, 2], "nose tip is nearer than the ears"
    assert 0.6 < np.ptp(lm[:, 2]) / np.ptp(lm[:, 0]) < 0.9
    assert face.presence > 0.9 and face.score > 0.5
    np.testing.assert_allclose(face.bbox, [*lm[:, :2].min(0), *lm[:, :2].max(0)])
    np.testing.assert_allclose(face.keypoints[0], _eye_centre(lm, (33, 133)), atol=1e-4)


@pytest.mark.parametrize("degrees", [-35, 20])
def test_landmarks_follow_a_rolled_face(landmarker, astronaut, degrees):
    """Rotating the photo rotates the landmarks with it (the ROI levels the eyes)."""
    base = landmarker.detect(astronaut)[0].landmarks
    m = cv2.getRotationMatrix2D((255.5, 255.5), degrees, 1.0)  # about the image centre, index frame
    rolled = cv2.warpAffine(astronaut, m, (512, 512), flags=cv2.INTER_LINEAR)
    faces = landmarker.detect(rolled)
    assert len(faces) == 1
    expected = (base[:, :2] - 0.5) @ m[:, :2].T + m[:, 2] + 0.5
    iod = np.linalg.norm(base[263, :2] - base[33, :2])
    assert np.linalg.norm(faces[0].landmarks[:, :2] - expected, axis=1).mean() < 0.03 * iod


def test_mirror_averaging_is_a_small_correction(landmarker, astronaut):
    single = landmarker.detect(astronaut, mirror=False)[0].landmarks
    averaged = landmarker.detect(astronaut, mirror=True)[0].landmarks
    iod = np.linalg.norm(single[263, :2] - single[33, :2])
    delta = np.linalg.norm(single[:, :2] - averaged[:, :2], axis=1)
    assert 0 < delta.mean() < 0.03 * iod


def test_no_face_gives_an_empty_list(landmarker):
    rng = np.random.default_rng(3)
    assert landmarker.detect(np.zeros((240, 320, 3), np.uint8)) == []
    smooth_noise = cv2.GaussianBlur(rng.integers(0, 256, (240, 320, 3), dtype=np.uint8), (9, 9), 3)
    assert landmarker.detect(smooth_noise) == []


def test_a_small_far_face_is_found_by_the_full_range_detector(landmarker, astronaut):
    face = cv2.resize(astronaut[40:220, 130:320], None, fx=0.65, fy=0.65, interpolation=cv2.INTER_AREA)
    canvas = np.full((480, 640, 3), 128, np.uint8)
    canvas[300:300 + face.shape[0], 450:450 + face.shape[1]] = face  # face ~70 px wide in 640
    assert landmarker.detectors[0].detect(canvas) == [], "short range should miss it (else no test)"
    faces = landmarker.detect(canvas)
    assert len(faces) == 1
    nose = faces[0].landmarks[1, :2]
    assert 450 < nose[0] < 450 + face.shape[1] and 300 < nose[1] < 300 + face.shape[0]


def test_several_faces_all_largest_first(landmarker, faces_dir):
    from magicmirror.media import read_image

    image = read_image(faces_dir / "expressions/face_recognition/two_people.jpg")
    faces = landmarker.detect(image)
    assert len(faces) == 2
    assert faces[0].area >= faces[1].area
    xs = sorted(float(f.landmarks[1, 0]) for f in faces)
    assert xs[0] < image.shape[1] / 2 < xs[1], "one face on each half"
    # the same photo with the right person shrunk: the left face must now come first
    h, w = image.shape[:2]
    shrunk = image.copy()
    right = cv2.resize(image[:, w // 2:], None, fx=0.6, fy=0.6, interpolation=cv2.INTER_AREA)
    shrunk[:, w // 2:] = 200
    shrunk[: right.shape[0], w // 2: w // 2 + right.shape[1]] = right
    faces = landmarker.detect(shrunk)
    assert len(faces) == 2 and faces[0].landmarks[1, 0] < w / 2 < faces[1].landmarks[1, 0]
    assert faces[0].area > 1.8 * faces[1].area


def test_group_photo_finds_every_annotated_face(landmarker, faces_dir):
    """PASCAL group photo with 7 dlib-annotated faces about 40 px wide."""
    from magicmirror.media import read_image

    image = read_image(faces_dir / "groundtruth/dlib_faces_pseudo/2008_004176.jpg")
    faces = landmarker.detect(image)
    assert len(faces) == 7
    assert all(a.area >= b.area for a, b in zip(faces, faces[1:], strict=False))


@pytest.mark.parametrize("bad", [np.zeros((10, 10, 3), np.float32), np.zeros((10, 10, 4), np.uint8),
                                 np.zeros((0, 10, 3), np.uint8), np.zeros((10, 10), np.uint8)])
def test_wrong_arrays_are_a_programming_error(landmarker, bad):
    from magicmirror.perception import VideoFaceTracker

    with pytest.raises(ValueError, match=r"\(h, w, 3\) uint8"):
        landmarker.detect(bad)
    with pytest.raises(ValueError):
        VideoFaceTracker(landmarker).process(bad)
