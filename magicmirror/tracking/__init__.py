"""Face tracking (paper section 5.1): per-frame rigid pose and ARKit-named blendshape weights.

`Tracker(model, settings).track(state, landmarks, gray, K) -> (FrameResult, TrackerState)`;
state is per session and passed in and out, so one Tracker serves many sessions.
"""

from magicmirror.tracking.tracker import FrameResult, Tracker, TrackerSettings, TrackerState

__all__ = ["FrameResult", "Tracker", "TrackerSettings", "TrackerState"]
