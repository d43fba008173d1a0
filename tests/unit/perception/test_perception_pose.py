"""head_pose against exact synthetic projections of the builtin canonical shape."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from magicmirror.errors import InputError
from magicmirror.frames import default_camera, head_euler_degrees
from magicmirror.perception.pose import head_pose

FRONTAL = np.diag([1.0, -1.0, -1.0])


@pytest.fixture(scope="module")
def canonical():
    from magicmirror.facemodel.library import load_builtin

    model = load_builtin()
    return model.landmark_vertices(model.neutral).astype(np.float64)


def _project(points, R, t, K):
    cam = points @ R.T + t
    return cam[:, :2] / cam[:, 2:] * np.diag(K)[:2] + K[:2, 2]


def _rotation(yaw, pitch, roll):
    rvec = np.radians([pitch, yaw, roll])
    return cv2.Rodrigues(rvec)[0]


@pytest.mark.parametrize("angles", [(0, 0, 0), (30, -10, 5), (-45, 15, -20)])
def test_recovers_an_exact_pose(canonical, angles):
    K = default_camera(640, 480)
    R_true = FRONTAL @ _rotation(*angles)
    t_true = np.array([3.0, -2.0, 60.0])
    uv = _project(canonical, R_true, t_true, K)
    landmarks = np.hstack([uv, np.zeros((468, 1))]).astype(np.float32)
    R, t = head_pose(landmarks, canonical, K)
    np.testing.assert_allclose(R, R_true, atol=1e-4)
    np.testing.assert_allclose(t, t_true, atol=5e-3)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_noisy_points_give_a_close_pose(canonical):
    K = default_camera(640, 480)
    R_true = FRONTAL @ _rotation(20, 5, 0)
    t_true = np.array([0.0, 0.0, 50.0])
    uv = _project(canonical, R_true, t_true, K) + np.random.default_rng(0).normal(0, 1.0, (468, 2))
    R, t = head_pose(uv, canonical, K)
    angle = np.degrees(np.arccos(np.clip((np.trace(R.T @ R_true) - 1) / 2, -1, 1)))
    assert angle < 1.0 and abs(t[2] - 50.0) < 1.0


def test_frontal_face_is_diag_1_minus1_minus1(canonical):
    K = default_camera(512, 512)
    uv = _project(canonical, FRONTAL, np.array([0, 0, 45.0]), K)
    R, _ = head_pose(uv, canonical, K)
    np.testing.assert_allclose(R, FRONTAL, atol=1e-5)
    np.testing.assert_allclose(head_euler_degrees(R), (0, 0, 0), atol=1e-3)


def test_euler_degrees_reads_back_yaw():
    yaw, pitch, roll = head_euler_degrees(FRONTAL @ _rotation(25, 0, 0))
    assert yaw == pytest.approx(25, abs=1e-6) and abs(pitch) < 1e-6 and abs(roll) < 1e-6


def test_astronaut_pose_is_plausible(landmarker, astronaut, canonical):
    face = landmarker.detect(astronaut)[0]
    K = default_camera(512, 512)
    R, t = head_pose(face.landmarks, canonical, K)
    yaw, pitch, roll = head_euler_degrees(R)
    assert abs(yaw) < 15 and abs(roll) < 10 and t[2] > 0
    reprojected = _project(canonical, R, t, K)
    iod = np.linalg.norm(face.landmarks[263, :2] - face.landmarks[33, :2])
    assert np.linalg.norm(reprojected - face.landmarks[:, :2], axis=1).mean() < 0.06 * iod


def test_degenerate_input_is_refused(canonical):
    with pytest.raises(InputError):
        head_pose(np.full((468, 3), np.nan), canonical, default_camera(10, 10))
