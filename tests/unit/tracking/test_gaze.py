"""Gaze from the iris centre: offsets to eyeLook* weights, and the offset itself."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.perception.eyes import iris_offset
from magicmirror.tracking.gaze import FULL_SIDEWAYS, gaze_weights, with_gaze


def test_looking_to_the_subjects_left_turns_the_left_eye_out_and_the_right_eye_in():
    w = gaze_weights({"L": (0.5 * FULL_SIDEWAYS, 0.0), "R": (0.5 * FULL_SIDEWAYS, 0.0)})
    assert w["eyeLookOut_L"] == pytest.approx(0.5) and w["eyeLookIn_R"] == pytest.approx(0.5)
    assert w["eyeLookIn_L"] == 0.0 and w["eyeLookOut_R"] == 0.0 and w["eyeLookUp_L"] == 0.0
    assert gaze_weights({"L": (-10.0, 10.0)})["eyeLookIn_L"] == 1.0  # clipped to [0, 1]
    assert gaze_weights({"L": (0.0, 10.0)})["eyeLookUp_L"] == 1.0


def test_with_gaze_replaces_only_the_eyelook_weights():
    names = ("jawOpen", "eyeLookOut_L", "eyeLookIn_L")
    w = np.array([0.3, 0.9, 0.9])
    out = with_gaze(w, names, {"L": (-0.5 * FULL_SIDEWAYS, 0.0)})
    np.testing.assert_allclose(out, [0.3, 0.0, 0.5])
    assert with_gaze(w, names, None) is w


def test_iris_offset_is_relative_to_the_corners():
    contour = np.zeros((71, 2))
    contour[0], contour[8] = (100.0, 50.0), (60.0, 50.0)  # corners 40 px apart, either order
    centre = np.array([[84.0, 46.0]] + [[0.0, 0.0]] * 4)  # 4 px right and 4 px up of the midpoint
    np.testing.assert_allclose(iris_offset(contour, centre), [0.1, 0.1])
