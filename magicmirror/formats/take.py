"""The one take format: per-frame head pose and ARKit weights, as every writer and reader has it.

Writers: `magicmirror track --out/--csv`, the video job (weights.json, weights.csv), the page's
recorder (clients/web/src/take_format.ts is generated from here). Readers: POST /v1/avatars/{id}/
animation, `magicmirror translate`, `magicmirror track --vmc` replay, the video job's GLB. JSON:

    {"format": "magicmirror.take", "version": 1, "fps": 30.0, "names": [Apple's 52 ARKit names],
     "units": UNITS, ...header extras (avatar, camera, summary)...,
     "frames": [{"index": 0, "time": 0.0, "lost": false,
                 "pose": {"rotation": 3×3, "translation": [x, y, z]}, "weights": [52 values]}, ...]}

Rotation: model frame -> OpenCV camera (tracking's R; a frontal face is diag(1, -1, -1));
translation: cm, camera frame; time: s from the take's start; weights in [0, 1]. A lost frame has
"pose" and "weights" null; in a Take's arrays it holds the last tracked frame's values (the first
tracked one before it). Readers also take the internal _L/_R names (converted to Apple's 52) and
the older video-job spelling (time_s, rotation, translation_cm at the frame's top level).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import APPLE_NAMES, ArkitMap
from magicmirror.frames import head_euler_degrees

FORMAT = "magicmirror.take"
VERSION = 1
UNITS = {"time": "s from the take's start", "rotation": "3x3, model frame -> OpenCV camera",
         "translation": "cm, OpenCV camera frame", "weights": "[0, 1], one per name"}
CSV_POSE = ("yaw_deg", "pitch_deg", "roll_deg", "qx", "qy", "qz", "qw", "tx_cm", "ty_cm", "tz_cm")
ROTATION_TOLERANCE = 0.05


class TakeError(InputError):
    """A take that cannot be read: the message names the field (frames.3.weights) and why."""


@dataclass
class Take:
    """times (F,) s strictly increasing from ≥ 0; weights (F, 52) in APPLE_NAMES order; rotations
    (F, 3, 3) model -> OpenCV camera; translations (F, 3) cm; lost (F,) bool (those frames hold
    the last tracked values); has_pose: False when no frame carries a pose (then identity-held
    rotations); quality (F,) tracking's 'good' | 'poor' | 'lost' or None; error_iod (F,) float
    (NaN where unknown) or None; meta: header extras kept as they are."""

    fps: float
    times: np.ndarray
    weights: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    lost: np.ndarray
    has_pose: bool = True
    quality: list[str | None] | None = None
    error_iod: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    names: tuple[str, ...] = APPLE_NAMES

    @property
    def n_frames(self) -> int:
        return len(self.times)


def from_tracking(fps: float, times: Sequence[float], weights: Sequence[np.ndarray | None],
                  rotations: Sequence[np.ndarray | None], translations: Sequence[np.ndarray | None],
                  names: Sequence[str], **extras) -> Take:
    """A take from per-frame tracking results (None where lost); weights in the rig's `names`
    (converted to Apple's 52). extras: quality, error_iod (F,) lists, meta dict."""
    lost = np.array([w is None for w in weights], bool)
    arkit = ArkitMap.of(tuple(names))
    rest = (np.zeros(len(APPLE_NAMES)), np.diag([1.0, -1.0, -1.0]), np.zeros(3))  # all lost: a record only
    take = Take(fps=float(fps), times=np.asarray(times, np.float64),
                weights=_held([None if w is None else arkit.weights_to_apple(w) for w in weights], rest[0]),
                rotations=_held(list(rotations), rest[1]), translations=_held(list(translations), rest[2]),
                lost=lost,
                quality=None if extras.get("quality") is None else list(extras["quality"]),
                error_iod=_optional(extras.get("error_iod")),
                meta=dict(extras.get("meta") or {}))
    _check_times(take.times)
    return take


def _optional(values) -> np.ndarray | None:
    return None if values is None else np.asarray([np.nan if v is None else v for v in values], np.float64)


def _held(values: list, default: np.ndarray) -> np.ndarray:
    """(F, ...) from a per-frame list with gaps (None): forward from the last value, the first
    before it; `default` everywhere when every value is None."""
    first = next((v for v in values if v is not None), default)
    out, last = [], first
    for v in values:
        last = v if v is not None else last
        out.append(np.asarray(last, np.float64))
    return np.stack(out)


def _check_times(t: np.ndarray) -> None:
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        raise TakeError(f"frames.{bad[0] + 1}.time: {t[bad[0] + 1]} s is not after the frame before")
    if len(t) and t[0] < 0:
        raise TakeError(f"frames.0.time: {t[0]} s is before the take's start")


def to_dict(take: Take) -> dict:
    """The JSON document of a take (lost frames with null pose and weights)."""
    frames = []
    for i in range(take.n_frames):
        frame: dict = {"index": i, "time": round(float(take.times[i]), 6), "lost": bool(take.lost[i])}
        if take.lost[i]:
            frame.update(pose=None, weights=None)
        else:
            frame["pose"] = {"rotation": np.round(take.rotations[i], 7).tolist(),
                             "translation": np.round(take.translations[i], 5).tolist()} if take.has_pose else None
            frame["weights"] = np.round(np.clip(take.weights[i], 0.0, 1.0), 6).tolist()
        if take.quality is not None and take.quality[i] is not None:
            frame["quality"] = take.quality[i]
        if take.error_iod is not None and np.isfinite(take.error_iod[i]):
            frame["error_iod"] = round(float(take.error_iod[i]), 6)
        frames.append(frame)
    return {"format": FORMAT, "version": VERSION, "fps": take.fps, "names": list(take.names),
            "units": UNITS, **take.meta, "frames": frames}


def write_json(take: Take, path: Path) -> Path:
    Path(path).write_text(json.dumps(to_dict(take)) + "\n")
    return Path(path)


def read_json(path: Path) -> Take:
    """A take file -> Take; TakeError naming the file and the field when it is not one."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise TakeError(f"{path}: not a readable JSON take ({exc})") from None
    try:
        return from_dict(doc)
    except TakeError as exc:
        raise TakeError(f"{path}: {exc}") from None


def from_dict(doc) -> Take:
    """A parsed take document -> Take, every field checked; TakeError naming the first bad one."""
    if not isinstance(doc, dict) or not isinstance(doc.get("frames"), list) or not doc["frames"]:
        raise TakeError("a take is an object with a non-empty 'frames' list")
    if doc.get("format", FORMAT) != FORMAT or int(doc.get("version", VERSION)) > VERSION:
        raise TakeError(f"format {doc.get('format')!r} version {doc.get('version')}: this reads "
                        f"{FORMAT} up to version {VERSION}")
    fps = _number(doc.get("fps", 30.0), "fps")
    if not 0 < fps <= 1000:
        raise TakeError(f"fps: {fps} is not in (0, 1000]")
    names = doc.get("names")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise TakeError("names: a list of ARKit blendshape names")
    try:
        arkit = ArkitMap.of(tuple(names))
    except ValueError as exc:
        raise TakeError(f"names: {exc}") from None
    parsed = [_frame(i, f, len(names)) for i, f in enumerate(doc["frames"])]
    times = [p[0] for p in parsed]
    if all(t is None for t in times):
        t = np.arange(len(times), dtype=np.float64) / fps
    elif any(t is None for t in times):
        raise TakeError("frames.time: give a time for every frame or for none (then index / fps)")
    else:
        t = np.asarray(times, np.float64)
    rotations, translations = [p[2] for p in parsed], [p[3] for p in parsed]
    has_pose = any(r is not None for r in rotations)
    weights = [p[1] for p in parsed]
    if all(w is None for w in weights):
        raise TakeError("frames: no frame of the take has a tracked face (all lost)")
    identity = np.diag([1.0, -1.0, -1.0])
    translations = [None if w is None else np.zeros(3) if tr is None else tr
                    for w, tr in zip(weights, translations, strict=True)]
    take = from_tracking(fps, t, weights, rotations if has_pose else [identity] * len(t), translations,
                         arkit.names,
                         quality=[p[4] for p in parsed], error_iod=[p[5] for p in parsed],
                         meta={k: v for k, v in doc.items() if k not in _HEADER})
    take.has_pose = has_pose
    if all(q is None for q in take.quality):
        take.quality = None
    if np.isnan(take.error_iod).all():
        take.error_iod = None
    return take


_HEADER = {"format", "version", "fps", "names", "units", "frames", "rig", "strength"}


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise TakeError(f"{where}: {value!r} is not a finite number")
    return float(value)


def _vector(value, shape: tuple[int, ...], where: str) -> np.ndarray:
    try:
        a = np.asarray(value, np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != shape or not np.isfinite(a).all():
        raise TakeError(f"{where}: expected {' × '.join(map(str, shape))} finite numbers")
    return a


def _frame(i: int, f, n_names: int):
    """(time or None, weights (n,) or None, rotation or None, translation or None, quality, error)."""
    if not isinstance(f, dict):
        raise TakeError(f"frames.{i}: not an object")
    time = f.get("time", f.get("time_s"))
    time = None if time is None else _number(time, f"frames.{i}.time")
    pose = f.get("pose") if "pose" in f else (
        {"rotation": f["rotation"], "translation": f.get("translation_cm")} if f.get("rotation") is not None
        else None)
    lost = bool(f.get("lost", False)) or f.get("weights") is None
    quality, error = f.get("quality"), f.get("error_iod")
    quality = None if quality is None else str(quality)
    error = None if error is None else _number(error, f"frames.{i}.error_iod")
    if lost:
        return time, None, None, None, quality, error
    if isinstance(f["weights"], list) and len(f["weights"]) != n_names:
        raise TakeError(f"frames.{i}.weights: {len(f['weights'])} values for {n_names} names")
    w = _vector(f["weights"], (n_names,), f"frames.{i}.weights")
    if w.min() < 0 or w.max() > 1:
        raise TakeError(f"frames.{i}.weights: values must lie in [0, 1]")
    rotation = translation = None
    if pose is not None:
        if not isinstance(pose, dict):
            raise TakeError(f"frames.{i}.pose: not an object")
        rotation = _vector(pose.get("rotation"), (3, 3), f"frames.{i}.pose.rotation")
        if np.abs(rotation.T @ rotation - np.eye(3)).max() > ROTATION_TOLERANCE or np.linalg.det(rotation) <= 0:
            raise TakeError(f"frames.{i}.pose.rotation: not a 3×3 rotation matrix")
        if pose.get("translation") is not None:
            translation = _vector(pose["translation"], (3,), f"frames.{i}.pose.translation")
    return time, w, rotation, translation, quality, error


def to_csv(take: Take) -> str:
    """One row per frame: index, time_s, lost, quality, error_iod, yaw/pitch/roll (display),
    the rotation as a quaternion (x, y, z, w; exact), translation cm, then the 52 weights.
    Lost frames leave pose and weights empty."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["index", "time_s", "lost", "quality", "error_iod", *CSV_POSE, *take.names])
    for i in range(take.n_frames):
        extras = ["" if take.quality is None or take.quality[i] is None else take.quality[i],
                  "" if take.error_iod is None or not np.isfinite(take.error_iod[i])
                  else round(float(take.error_iod[i]), 6)]
        row = [i, round(float(take.times[i]), 6), int(take.lost[i]), *extras]
        if take.lost[i]:
            writer.writerow(row + [""] * (len(CSV_POSE) + len(take.names)))
            continue
        pose = [""] * len(CSV_POSE)
        if take.has_pose:
            q = Rotation.from_matrix(take.rotations[i]).as_quat()
            pose = [*(round(a, 3) for a in head_euler_degrees(take.rotations[i])), *np.round(q, 8).tolist(),
                    *np.round(take.translations[i], 5).tolist()]
        writer.writerow(row + pose + np.round(take.weights[i], 6).tolist())
    return out.getvalue()


def write_csv(take: Take, path: Path) -> Path:
    Path(path).write_text(to_csv(take))
    return Path(path)


def from_csv(text: str) -> Take:
    """to_csv's text -> Take (fps from the median frame interval); TakeError on a bad cell."""
    rows = list(csv.reader(io.StringIO(text)))
    if len(rows) < 2 or rows[0][:3] != ["index", "time_s", "lost"]:
        raise TakeError("not a take CSV (its first columns are index, time_s, lost)")
    head = rows[0]
    names = head[5 + len(CSV_POSE):]
    frames = []
    for i, row in enumerate(rows[1:]):
        if len(row) != len(head):
            raise TakeError(f"row {i + 2}: {len(row)} cells for {len(head)} columns")
        cell = dict(zip(head, row, strict=True))
        try:
            frame: dict = {"time": float(cell["time_s"]), "lost": cell["lost"] == "1"}
            if cell["quality"]:
                frame["quality"] = cell["quality"]
            if cell["error_iod"]:
                frame["error_iod"] = float(cell["error_iod"])
            if not frame["lost"]:
                frame["weights"] = [float(cell[n]) for n in names]
                if cell["qw"]:
                    q = [float(cell[k]) for k in ("qx", "qy", "qz", "qw")]
                    frame["pose"] = {"rotation": Rotation.from_quat(q).as_matrix().tolist(),
                                     "translation": [float(cell[k]) for k in ("tx_cm", "ty_cm", "tz_cm")]}
        except ValueError as exc:
            raise TakeError(f"row {i + 2}: {exc}") from None
        frames.append(frame)
    times = np.array([f["time"] for f in frames])
    fps = round(float(1.0 / np.median(np.diff(times))), 3) if len(times) > 1 and np.all(np.diff(times) > 0) else 30.0
    return from_dict({"fps": fps, "names": names, "frames": frames})


def read_csv(path: Path) -> Take:
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise TakeError(f"{path}: not a readable CSV take ({exc})") from None
    try:
        return from_csv(text)
    except TakeError as exc:
        raise TakeError(f"{path}: {exc}") from None


def read_take(path: Path) -> Take:
    """A take file, JSON or CSV (by its extension)."""
    return read_csv(path) if Path(path).suffix.lower() == ".csv" else read_json(path)


def typescript_module() -> str:
    """clients/web/src/take_format.ts: the take's types and header for the page's recorder
    (`python -m magicmirror.formats.take > clients/web/src/take_format.ts`; a test keeps it current)."""
    units = json.dumps(UNITS, ensure_ascii=False)
    return f"""// Generated by `python -m magicmirror.formats.take` from magicmirror/formats/take.py: do not edit.
// The one take format (per-frame head pose and Apple's 52 ARKit weights) that the recorder writes.

export const TAKE_FORMAT = "{FORMAT}";
export const TAKE_VERSION = {VERSION};
export const TAKE_UNITS = {units} as const;

export interface TakePose {{
  /** 3×3, model frame -> OpenCV camera (tracking's R) */
  rotation: number[][];
  /** cm, OpenCV camera frame */
  translation: number[];
}}

export interface TakeFrame {{
  index: number;
  /** seconds from the take's first frame */
  time: number;
  lost: boolean;
  /** one per name, in [0, 1]; null when the face was lost */
  weights: number[] | null;
  /** null when lost */
  pose: TakePose | null;
}}

export interface Take {{
  format: typeof TAKE_FORMAT;
  version: typeof TAKE_VERSION;
  fps: number;
  /** Apple's 52 ARKit names, the order of every frame's weights */
  names: string[];
  units: typeof TAKE_UNITS;
  frames: TakeFrame[];
}}
"""


if __name__ == "__main__":
    print(typescript_module(), end="")
