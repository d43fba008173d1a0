"""The live trackers' calibration: the driver's face refitted after the first second and after a
calibrate control, in the desktop tracker (CalibratingTracker) and the live session pipeline."""

from __future__ import annotations

import numpy as np
import pytest

from magicmirror.frames import default_camera
from magicmirror.offline.driver import CalibratingTracker
from magicmirror.offline.track import detect_landmarks
from magicmirror.proto_gen import live_pb2 as pb
from magicmirror.settings import get_settings


@pytest.fixture(scope="module")
def clip(faces_dir):
    return detect_landmarks(faces_dir / "videos/liveportrait/d3.mp4", get_settings().model_dir, max_frames=75)


@pytest.mark.slow
def test_calibrates_after_a_second_and_again_on_request(clip):
    driver = CalibratingTracker(default_camera(*clip.size), background=False)
    weights, asked = [], False
    for t, lm in zip(clip.times, clip.marks, strict=True):
        if t >= 1.1 and not asked:
            driver.calibrate()
            asked = True
        _, w = driver.track(t, lm)
        weights.append(w)
        if t < 1.0:
            assert driver.calibrations == 0
    assert driver.calibrations == 2  # after the first second, and a second after the request
    assert len(weights[0]) == 52
    # calibrated on the driver's own face, their frames read as less expression than on the
    # uncalibrated builtin face (d3's first second holds a wink, so not all of it is rest)
    plain = CalibratingTracker(default_camera(*clip.size), span_s=1e9, background=False)  # never calibrates
    raw = [plain.track(t, lm)[1] for t, lm in zip(clip.times, clip.marks, strict=True)]
    later = [i for i, t in enumerate(clip.times) if 1.0 <= t < 1.4 and weights[i] is not None]
    assert np.median([weights[i] for i in later], axis=0).sum() < np.median([raw[i] for i in later], axis=0).sum()


@pytest.mark.slow
def test_the_fit_runs_beside_the_tracking_and_takes_over_when_done(clip):
    driver = CalibratingTracker(default_camera(*clip.size), span_s=0.3)
    first = driver.model
    for t, lm in zip(clip.times, clip.marks, strict=True):
        driver.track(t, lm)
        if t > 0.3:
            break
    assert driver.calibrations == 0 and driver._fitting is not None  # fitting; frames still tracked
    driver._fitting[0].join(timeout=60)
    driver.track(clip.times[20], clip.marks[20])
    assert driver.calibrations == 1 and driver.model is not first


def test_a_calibrate_control_restarts_the_pipelines_calibration():
    from magicmirror.facemodel.library import builtin_blendshapes
    from magicmirror.live.pipeline import Controls, TrackingPipeline
    from magicmirror.tracking import Tracker

    controls = Controls()
    controls.apply(pb.LiveControl(strength=0.5, mode=pb.MODE_REGULAR, calibrate=True))
    assert controls.calibrate and controls.strength == 0.5
    model = builtin_blendshapes()
    p = TrackingPipeline(model, None, Tracker(model), None, pb.VERTEX_FLOAT32)
    p.controls = controls
    driver = p._driver(default_camera(640, 480))
    assert driver._collecting and not controls.calibrate
    driver._collecting = False  # as after the first second
    controls.apply(pb.LiveControl(strength=0.5, calibrate=True))
    assert p._driver(default_camera(640, 480)) is driver and driver._collecting
