"""Neutral calibration of a live session: the expression a person holds at rest becomes weight 0.

A webcam subject's resting face rarely fits the avatar's neutral exactly (a slight smile, eyes
a little narrowed), so some weights sit above zero all the time and the avatar never rests.
NeutralCalibration averages the tracked weights over a window of capture time (the session's
first second, and again whenever the user asks), then maps each weight w to
clip((w - r) / (1 - r), 0, 1) with r the resting value: rest reads 0, a full expression still 1.
"""

from __future__ import annotations

import numpy as np

WINDOW_MS = 1000.0
MAX_REST = 0.95  # keeps 1 - r away from 0 (a weight at rest near 1 would amplify noise)


class NeutralCalibration:
    """Per session. feed(capture_ms, weights) -> calibrated weights; reset() starts a new window.

    weights (k,) in [0, 1]; capture_ms: the frame's capture time, ms (any monotonic clock).
    While a window is open the weights pass through with the previous calibration (none at first)."""

    def __init__(self, window_ms: float = WINDOW_MS) -> None:
        self.window_ms = window_ms
        self.rest: np.ndarray | None = None
        self._start: float | None = None
        self._sum: np.ndarray | None = None
        self._count = 0
        self.collecting = True

    def reset(self) -> None:
        """Take the next window's mean expression as the new rest."""
        self.collecting, self._start, self._sum, self._count = True, None, None, 0

    def feed(self, capture_ms: float, weights: np.ndarray) -> np.ndarray:
        w = np.asarray(weights, np.float64)
        if self.collecting:
            self._collect(capture_ms, w)
        if self.rest is None or self.rest.shape != w.shape:
            return w
        return np.clip((w - self.rest) / (1.0 - self.rest), 0.0, 1.0)

    def _collect(self, capture_ms: float, w: np.ndarray) -> None:
        if self._start is None or self._sum is None or self._sum.shape != w.shape:
            self._start, self._sum, self._count = capture_ms, np.zeros_like(w), 0
        self._sum += w
        self._count += 1
        if capture_ms - self._start >= self.window_ms:
            self.rest = np.minimum(self._sum / self._count, MAX_REST)
            self.collecting = False
