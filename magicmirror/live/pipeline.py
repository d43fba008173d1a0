"""One live session's processing: a short loop over named steps, with its state and counters.

TrackingPipeline: BusInput entries -> (stream, payload) outputs. Per read of the input stream it
applies the controls, keeps the newest frame (magicmirror.live.dropping), skips it too if it is
older than `max_age_ms`, and runs decode -> landmarks -> track -> [translate] -> encode.
TranslationPipeline does the translate step alone, for the split deployment.
Neither touches Redis: services.platform.runtime moves the bytes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import APPLE_NAMES, ArkitMap
from magicmirror.facemodel.blendshapes import BlendshapeModel
from magicmirror.frames import default_camera
from magicmirror.live import steps
from magicmirror.live.dropping import DropCounter, select_newest
from magicmirror.live.wire import decode_vertices, downscale_level, encode_vertices, error_message, frame_geometry
from magicmirror.offline.driver import CalibratingTracker
from magicmirror.proto_gen import live_pb2 as pb
from magicmirror.translation.styles import style_names

Output = tuple[str, bytes]  # (stream name: "out" or "tracked", payload)


class SessionFailed(Exception):
    """Too many consecutive failures: the session ends with this reason."""


Translate = Callable[[np.ndarray, float, str], np.ndarray]  # (regular vertices, strength, shape style)


@dataclass
class Controls:
    """The session's output settings; shape_style "" is the translator's default style."""

    mode: int = pb.MODE_CARICATURE
    strength: float = 1.0
    shape_style: str = ""
    calibrate: bool = False  # asked for, not yet started

    def apply(self, control: pb.LiveControl) -> None:
        if control.mode != pb.MODE_UNSPECIFIED:
            self.mode = control.mode
        self.strength = control.strength
        self.calibrate = self.calibrate or control.calibrate
        if control.shape_style:
            self.shape_style = control.shape_style

    def checkpoint(self) -> dict[str, float]:
        """mode, strength and the style as its index in styles.style_names() (−1: default): the
        session checkpoint holds numbers."""
        names = style_names()
        return {"mode": self.mode, "strength": self.strength,
                "shape_style": float(names.index(self.shape_style)) if self.shape_style in names else -1.0}

    @classmethod
    def from_checkpoint(cls, cp: dict[str, float]) -> Controls:
        index, names = int(cp.get("shape_style", -1)), style_names()
        return cls(int(cp.get("mode", pb.MODE_CARICATURE)), cp.get("strength", 1.0),
                   names[index] if 0 <= index < len(names) else "")


@dataclass
class FailureCap:
    """Counts consecutive failed frames; `limit` in a row ends the session."""

    limit: int = 30
    in_a_row: int = 0

    def ok(self) -> None:
        self.in_a_row = 0

    def failed(self, reason: str) -> None:
        self.in_a_row += 1
        if self.in_a_row >= self.limit:
            raise SessionFailed(f"{self.in_a_row} frames in a row failed; last: {reason}")


def now_ms() -> float:
    return time.time() * 1000.0


class TrackingPipeline:
    """decode -> landmarks -> track -> [translate] -> encode, for one session.

    model: the avatar's BlendshapeModel; face_tracker: perception.VideoFaceTracker; tracker:
    tracking.Tracker, whose settings the session's own tracker takes: the driver's face is tracked
    (offline.driver.CalibratingTracker: calibrated over the session's first second and on a
    calibrate control), and the weights drive the avatar's rig by name; translate: callable (n, 3)
    regular vertices, strength, shape style -> (n, 3) caricature vertices with the session's
    smoothing, or None when a translation service does it (split)
    or no translator exists (results then say mode REGULAR); encoding: VertexEncoding.
    """

    def __init__(self, model: BlendshapeModel, face_tracker, tracker,
                 translate: Translate | None, encoding: int,
                 split: bool = False, max_age_ms: float = 250.0, max_pixels: int = 1920 * 1920,
                 checkpoint: dict[str, float] | None = None) -> None:
        self.model, self.face_tracker, self.tracker = model, face_tracker, tracker
        self.translate, self.encoding, self.split = translate, encoding, split
        self.max_age_ms, self.max_pixels = max_age_ms, max_pixels
        self.driver: CalibratingTracker | None = None  # made for the first frame's camera
        cp = checkpoint or {}
        self.controls = Controls.from_checkpoint(cp)
        self.drops = DropCounter(int(cp.get("last_index", 0)), int(cp.get("dropped", 0)))
        self.failures = FailureCap()
        self.results = 0

    def start_message(self, session_id: str, avatar_id: str) -> Output:
        """The SessionStart a client gets once this pipeline is ready (again after a takeover)."""
        start = pb.SessionStart(session_id=session_id, avatar_id=avatar_id,
                                blendshape_names=list(APPLE_NAMES),
                                n_vertices=int(self.model.b0.shape[0]), vertex_encoding=self.encoding)
        return "out", pb.ServerMessage(start=start).SerializeToString()

    def checkpoint(self) -> dict[str, float]:
        """What a new owner needs to continue the session's counts and controls."""
        return {"last_index": self.drops.last_index, "dropped": self.drops.dropped, **self.controls.checkpoint()}

    def handle(self, payloads: list[bytes]) -> list[Output]:
        # After a takeover the new owner re-reads entries its predecessor already handled.
        entries = [e for e in map(pb.BusInput.FromString, payloads) if e.index > self.drops.last_index]
        batch = select_newest(entries)
        for control in batch.controls:
            self.controls.apply(control)
        frame = batch.frame
        if frame is not None and now_ms() - frame.received_ts_ms > self.max_age_ms:
            frame = None  # stale: a result for it would arrive too late to be useful
        self.drops.account([e.index for e in entries], len(batch.controls), int(frame is not None))
        if frame is None:
            return []
        return [self._process(frame)]

    def _process(self, entry: pb.BusInput) -> Output:
        frame = entry.message.frame
        picked = now_ms()
        t0 = time.perf_counter()
        frame_w, frame_h, scale = frame_geometry(frame)
        # an image the client already reduced is decoded whole
        reduction = self.face_tracker.reduction() if scale == 1.0 else 1
        try:
            rgb = steps.decode_frame(frame, self.max_pixels, reduction)
        except InputError as exc:
            self.failures.failed(str(exc))
            return "out", error_message(pb.Error.BAD_IMAGE, str(exc), seq=frame.seq)
        t1 = time.perf_counter()
        face = steps.find_face(self.face_tracker, rgb, scale * (1.0 if rgb.shape[1] == frame.width else 2.0))
        t2 = time.perf_counter()
        driver = self._driver(default_camera(frame_w, frame_h))
        frame_result, apple = driver.track(entry.received_ts_ms / 1000.0, face.landmarks if face else None,
                                       face.iris_offsets if face else None)
        t3 = time.perf_counter()
        vertices = None if frame_result.lost else steps.regular_vertices(
            self.model, rig_weights(driver.model.names, self.model.names, frame_result.weights))
        mode = pb.MODE_REGULAR
        if vertices is not None and not self.split and self.translate is not None \
                and self.controls.mode == pb.MODE_CARICATURE:
            vertices = self.translate(vertices, self.controls.strength, self.controls.shape_style)
            mode = pb.MODE_CARICATURE
        t4 = time.perf_counter()
        result = pb.LiveResult(seq=frame.seq, capture_ts_ms=frame.capture_ts_ms, mode=mode,
                               strength=self.controls.strength, shape_style=self.controls.shape_style,
                               dropped=self.drops.dropped,
                               max_downscale=downscale_level(self.face_tracker.max_scale()))
        encoding = pb.VERTEX_FLOAT32 if self.split else self.encoding
        steps.fill_result(result, frame_result, vertices, encoding, apple)
        tm = result.timings
        tm.decode_ms, tm.landmarks_ms = (t1 - t0) * 1e3, (t2 - t1) * 1e3
        tm.track_ms, tm.translate_ms = (t3 - t1) * 1e3, (t4 - t3) * 1e3
        tm.queue_ms = picked - entry.received_ts_ms
        tm.total_ms = now_ms() - entry.received_ts_ms
        self.failures.ok()
        self.results += 1
        if self.split:
            tracked = pb.BusTracked(result=result, received_ts_ms=entry.received_ts_ms,
                                    mode=self.controls.mode, strength=self.controls.strength,
                                    shape_style=self.controls.shape_style)
            return "tracked", tracked.SerializeToString()
        return "out", pb.ServerMessage(result=result).SerializeToString()


    def _driver(self, camera: np.ndarray) -> CalibratingTracker:
        """The session's tracker of the driver's face, for this camera (a new frame size starts a
        new one); a pending calibrate control starts its window."""
        if self.driver is None or not np.array_equal(self.driver.K, camera):
            self.driver = CalibratingTracker(camera, self.tracker.settings)
        if self.controls.calibrate:
            self.driver.calibrate()
            self.controls.calibrate = False
        return self.driver


def rig_weights(driver_names: tuple[str, ...], rig_names: tuple[str, ...], weights: np.ndarray) -> np.ndarray:
    """(k_driver,) weights -> (k_rig,) by name; a rig name the driver lacks through Apple's 52."""
    if driver_names == rig_names:
        return weights
    apple = ArkitMap.of(rig_names).weights_from_apple(ArkitMap.of(driver_names).weights_to_apple(weights))
    column = {n: i for i, n in enumerate(driver_names)}
    return np.array([weights[column[n]] if n in column else apple[j] for j, n in enumerate(rig_names)])


class TranslationPipeline:
    """The translate step alone (split deployment): BusTracked entries -> ServerMessage results.

    Keeps only the newest tracked result of each read (the older ones are counted as dropped on
    top of what tracking dropped)."""

    def __init__(self, translate: Translate, encoding: int,
                 max_age_ms: float = 250.0) -> None:
        self.translate, self.encoding, self.max_age_ms = translate, encoding, max_age_ms
        self.skipped = 0
        self.failures = FailureCap()

    def handle(self, payloads: list[bytes]) -> list[Output]:
        self.skipped += len(payloads) - 1
        tracked = pb.BusTracked.FromString(payloads[-1])
        if now_ms() - tracked.received_ts_ms > self.max_age_ms:
            self.skipped += 1
            return []
        result = tracked.result
        t0 = time.perf_counter()
        if not result.lost:
            vertices = decode_vertices(result.vertices, result.vertex_encoding)
            if tracked.mode == pb.MODE_CARICATURE:
                vertices = self.translate(vertices, tracked.strength, tracked.shape_style)
                result.mode = pb.MODE_CARICATURE
            result.vertices = encode_vertices(vertices, self.encoding)
            result.vertex_encoding = self.encoding
        result.dropped += self.skipped
        result.timings.translate_ms = (time.perf_counter() - t0) * 1e3
        result.timings.total_ms = now_ms() - tracked.received_ts_ms
        self.failures.ok()
        return [("out", pb.ServerMessage(result=result).SerializeToString())]
