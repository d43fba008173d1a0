"""A stream's tracker that calibrates its driver: the live trackers' per-frame step (`magicmirror
live`, the live session pipeline).

Frames are tracked with the builtin pack from the first one; the landmarks of the first
`span_s` seconds (and of the `span_s` after each calibrate()) are collected, then the driver's
identity and resting expression are fitted to them (offline.track.calibrate_driver) and tracking
continues on that model, so the driver's neutral face gives near-zero weights on any avatar.
The fit takes 0.3-2 s (load 1-11), so by default it runs on a thread of its own while frames
go on being tracked with the previous model; the new one takes over at the next frame after.
"""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np

from magicmirror.facemodel.arkit import ArkitMap
from magicmirror.offline.track import MIN_CALIBRATION_FRAMES, calibrate_driver
from magicmirror.tracking import FrameResult, Tracker, TrackerSettings
from magicmirror.tracking.gaze import with_gaze


class CalibratingTracker:
    """track(time_s, landmarks) -> (FrameResult, Apple weights (52,) or None when lost).

    K (3, 3) the camera; background=False fits in the calling thread (tests, offline use)."""

    def __init__(self, K: np.ndarray, settings: TrackerSettings | None = None, span_s: float = 1.0,
                 background: bool = True) -> None:
        self.K, self.settings, self.span_s, self.background = K, settings or TrackerSettings(), span_s, background
        self._use(calibrate_driver([], K, self.settings))
        self.calibrations = 0
        self._collecting = True
        self._window_start: float | None = None  # None: the window starts at the next face
        self._collected: list[np.ndarray] = []
        self._fitting: tuple[threading.Thread, dict] | None = None

    def _use(self, model) -> None:
        self.model, self.tracker = model, Tracker(model, self.settings)
        self.state, self.arkit = self.tracker.new_state(), ArkitMap.of(model.names)

    def calibrate(self) -> None:
        """Collect the next `span_s` seconds (the driver holds a neutral face) and refit on them."""
        self._collecting, self._window_start, self._collected = True, None, []

    def _fit(self, frames: list[np.ndarray]) -> None:
        if not self.background:
            self._use(calibrate_driver(frames, self.K, self.settings))
            self.calibrations += 1
            return
        box: dict = {}
        thread = threading.Thread(target=lambda: box.update(model=calibrate_driver(frames, self.K, self.settings)),
                                  name="driver-calibration", daemon=True)
        thread.start()
        self._fitting = (thread, box)

    def _collect(self, time_s: float, landmarks: np.ndarray) -> None:
        if self._window_start is None:
            self._window_start = time_s
        self._collected.append(landmarks)
        if time_s - self._window_start >= self.span_s and len(self._collected) >= MIN_CALIBRATION_FRAMES:
            self._fit(self._collected)
            self._collecting, self._collected = False, []

    def track(self, time_s: float, landmarks: np.ndarray | None, iris_offsets: dict | None = None
              ) -> tuple[FrameResult, np.ndarray | None]:
        """iris_offsets: the iris model's (perception.Face.iris_offsets); with them the eyeLook*
        weights are the gaze (tracking.gaze), which the landmarks alone cannot see."""
        if self._fitting is not None and not self._fitting[0].is_alive():
            model = self._fitting[1].get("model")
            self._fitting = None
            if model is not None:
                self._use(model)
                self.calibrations += 1
        if self._collecting and landmarks is not None and self._fitting is None:
            self._collect(time_s, landmarks)
        result, self.state = self.tracker.track(self.state, landmarks, None, self.K)
        if iris_offsets and not result.lost:
            result = replace(result, weights=with_gaze(result.weights, self.model.names, iris_offsets))
        return result, None if result.lost else self.arkit.weights_to_apple(result.weights)
