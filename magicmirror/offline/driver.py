"""A stream's tracker that calibrates its driver: the desktop tracker's (`magicmirror live`) per-frame step.

Frames are tracked with the builtin pack from the first one; the landmarks of the first
`span_s` seconds (and of the `span_s` after each calibrate()) are collected, then the driver's
identity and resting expression are fitted to them (offline.track.calibrate_driver) and tracking
continues on that model, so the driver's neutral face gives near-zero weights on any avatar.
"""

from __future__ import annotations

import numpy as np

from magicmirror.facemodel.arkit import ArkitMap
from magicmirror.offline.track import MIN_CALIBRATION_FRAMES, calibrate_driver
from magicmirror.tracking import FrameResult, Tracker, TrackerSettings


class CalibratingTracker:
    """track(time_s, landmarks) -> (FrameResult, Apple weights (52,) or None when lost)."""

    def __init__(self, K: np.ndarray, settings: TrackerSettings | None = None, span_s: float = 1.0) -> None:
        self.K, self.settings, self.span_s = K, settings or TrackerSettings(), span_s
        self._use(calibrate_driver([], K, self.settings))
        self.calibrations = 0
        self._collecting = True
        self._window_start: float | None = None  # None: the window starts at the next face
        self._collected: list[np.ndarray] = []

    def _use(self, model) -> None:
        self.model, self.tracker = model, Tracker(model, self.settings)
        self.state, self.arkit = self.tracker.new_state(), ArkitMap.of(model.names)

    def calibrate(self) -> None:
        """Collect the next `span_s` seconds (the driver holds a neutral face) and refit on them."""
        self._collecting, self._window_start, self._collected = True, None, []

    def track(self, time_s: float, landmarks: np.ndarray | None) -> tuple[FrameResult, np.ndarray | None]:
        if self._collecting and landmarks is not None:
            if self._window_start is None:
                self._window_start = time_s
            self._collected.append(landmarks)
            if time_s - self._window_start >= self.span_s and len(self._collected) >= MIN_CALIBRATION_FRAMES:
                self._use(calibrate_driver(self._collected, self.K, self.settings))
                self._collecting, self._collected = False, []
                self.calibrations += 1
        result, self.state = self.tracker.track(self.state, landmarks, None, self.K)
        return result, None if result.lost else self.arkit.weights_to_apple(result.weights)
