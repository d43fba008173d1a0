"""The one take format: every writer's output read by every reader, pose and timing included;
bad takes refused naming the field; the page's generated types current."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from magicmirror.facemodel.arkit import APPLE_NAMES, NAMES
from magicmirror.formats import take as takes
from magicmirror.formats.take import TakeError

REPO = Path(__file__).resolve().parents[3]
FRONTAL = np.diag([1.0, -1.0, -1.0])


def tracked(n: int = 12, lost=(3, 4)) -> takes.Take:
    """A take as tracking makes it: the internal 53 names, a turning head, two lost frames."""
    rng = np.random.default_rng(0)
    turns = FRONTAL @ Rotation.from_euler("yx", rng.uniform(-25, 25, (n, 2)), degrees=True).as_matrix()
    weights = [None if i in lost else rng.uniform(0, 1, len(NAMES)) for i in range(n)]
    return takes.from_tracking(30.0, np.arange(n) / 30.0 + 0.5, weights,
                               [None if i in lost else turns[i] for i in range(n)],
                               [None if i in lost else np.array([i, -i, 60.0]) for i in range(n)], NAMES,
                               quality=["good"] * n, error_iod=[0.01] * n, meta={"avatar": "x"})


def recorder_take(take: takes.Take) -> dict:
    """What clients/web/src/recorder.ts writes for the same frames (its fields, its rounding)."""
    frames = [{"index": i, "time": round(float(take.times[i] - take.times[0]), 4), "lost": bool(take.lost[i]),
               "weights": None if take.lost[i] else [round(float(w), 4) for w in take.weights[i]],
               "pose": None if take.lost[i] else {"rotation": np.round(take.rotations[i], 6).tolist(),
                                                   "translation": np.round(take.translations[i], 4).tolist()}}
              for i in range(take.n_frames)]
    return {"format": takes.FORMAT, "version": takes.VERSION, "fps": 30.0, "names": list(APPLE_NAMES),
            "units": takes.UNITS, "frames": frames}


def write(kind: str, take: takes.Take, folder: Path) -> Path:
    if kind == "json":  # track --out and the video job's weights.json
        return takes.write_json(take, folder / "weights.json")
    if kind == "csv":  # track --csv and the video job's weights.csv
        return takes.write_csv(take, folder / "weights.csv")
    path = folder / "recorded.json"  # the page's recorder
    path.write_text(json.dumps(recorder_take(take)))
    return path


def read_translate(path: Path) -> tuple[np.ndarray, float]:
    from magicmirror.translation.avatar import read_weights_json

    w, fps = read_weights_json(path, NAMES)  # `magicmirror translate`, in the rig's names
    from magicmirror.facemodel.arkit import ArkitMap

    return ArkitMap.of(NAMES).weights_to_apple(w), fps


def read_route(path: Path):
    from services.gateway.routes.animation import take_arrays
    from services.gateway.schemas import TakeIn

    if path.suffix == ".csv":
        doc = takes.to_dict(takes.read_csv(path))
    else:
        doc = json.loads(path.read_text())
    return take_arrays(TakeIn.model_validate(doc))


def read_vmc(path: Path) -> list:
    from magicmirror.cli.vmc_out import replay

    class Capture:
        frames = 0
        sent: list = []

        def send(self, weights, R):
            self.sent.append((np.array(weights), None if R is None else np.array(R)))
            self.frames += 1

    sender = Capture()
    now = [0.0]
    replay(takes.read_take(path), sender, clock=lambda: now[0], sleep=lambda s: now.__setitem__(0, now[0] + s))
    return sender.sent


@pytest.mark.parametrize("writer", ["json", "csv", "recorder"])
def test_every_writer_is_read_by_every_reader_with_pose_and_timing(writer, tmp_path):
    source = tracked()
    path = write(writer, source, tmp_path)
    tol = 1e-4 if writer == "recorder" else 1e-6  # the recorder rounds to 4 decimals
    times = source.times - (source.times[0] if writer == "recorder" else 0.0)
    ok = ~source.lost
    # formats.take itself (the video job's GLB and `track --vmc` read through it)
    got = takes.read_take(path)
    assert got.names == APPLE_NAMES and got.n_frames == source.n_frames and got.has_pose
    np.testing.assert_array_equal(got.lost, source.lost)
    np.testing.assert_allclose(got.times, times, atol=tol)
    np.testing.assert_allclose(got.weights[ok], source.weights[ok], atol=tol)
    np.testing.assert_allclose(got.rotations[ok], source.rotations[ok], atol=tol)
    np.testing.assert_allclose(got.translations[ok], source.translations[ok], atol=tol)
    assert got.fps == pytest.approx(30.0, abs=1e-3)
    # POST /animation's reader: times from 0, Apple weights, rotation and translation
    t, w, R, tr = read_route(path)
    np.testing.assert_allclose(t, times - times[0], atol=tol)
    np.testing.assert_allclose(w[ok], source.weights[ok], atol=tol)
    np.testing.assert_allclose(R[ok], source.rotations[ok], atol=tol)
    np.testing.assert_allclose(tr[ok], source.translations[ok], atol=tol)
    # `magicmirror translate`
    w, fps = read_translate(path)
    np.testing.assert_allclose(w[ok], source.weights[ok], atol=tol)
    assert fps == pytest.approx(30.0, abs=1e-3)
    # VMC replay: one bundle a frame, lost frames holding the last tracked values
    sent = read_vmc(path)
    assert len(sent) == source.n_frames
    np.testing.assert_allclose(sent[4][0], source.weights[2], atol=tol)
    np.testing.assert_allclose(sent[5][1], source.rotations[5], atol=tol)


def test_json_round_trip_keeps_lost_frames_quality_and_header_extras(tmp_path):
    source = tracked()
    doc = json.loads(takes.write_json(source, tmp_path / "w.json").read_text())
    assert doc["format"] == "magicmirror.take" and doc["names"] == list(APPLE_NAMES) and doc["avatar"] == "x"
    assert doc["frames"][3] == {"index": 3, "time": 0.6, "lost": True, "pose": None, "weights": None,
                                "quality": "good", "error_iod": 0.01}
    again = takes.to_dict(takes.from_dict(doc))
    assert again == doc


def test_older_spellings_are_read_internal_names_and_the_video_jobs_top_level_pose():
    w = np.linspace(0, 1, len(NAMES))
    doc = {"fps": 25, "names": list(NAMES),
           "frames": [{"index": 0, "time_s": 0.0, "lost": False, "weights": w.tolist(),
                       "rotation": FRONTAL.tolist(), "translation_cm": [1, 2, 50]}]}
    take = takes.from_dict(doc)
    assert take.names == APPLE_NAMES and take.has_pose
    np.testing.assert_allclose(take.translations[0], [1, 2, 50])
    inner = (w[NAMES.index("browInnerUp_L")] + w[NAMES.index("browInnerUp_R")]) / 2
    assert take.weights[0, APPLE_NAMES.index("browInnerUp")] == pytest.approx(inner)


@pytest.mark.parametrize(("doc", "needle"), [
    ({"names": ["jawOpen"], "frames": []}, "non-empty 'frames'"),
    ({"format": "other", "names": ["jawOpen"], "frames": [{"weights": [0.1]}]}, "format 'other'"),
    ({"names": ["notAShape"], "frames": [{"weights": [0.1]}]}, "notAShape"),
    ({"names": ["jawOpen"], "frames": [{"weights": [0.1, 0.2]}]}, "frames.0.weights: 2 values for 1"),
    ({"names": ["jawOpen"], "frames": [{"weights": [1.5]}]}, "[0, 1]"),
    ({"names": ["jawOpen"], "frames": [{"weights": [float("nan")]}]}, "finite"),
    ({"names": ["jawOpen"], "frames": [{"lost": True}]}, "all lost"),
    ({"names": ["jawOpen"], "frames": [{"time": 0.5, "weights": [0.1]}, {"time": 0.5, "weights": [0.1]}]},
     "frames.1.time"),
    ({"names": ["jawOpen"], "frames": [{"time": 0.0, "weights": [0.1]}, {"weights": [0.1]}]}, "every frame"),
    ({"names": ["jawOpen"], "frames": [{"weights": [0.1], "pose": {"rotation": [[2, 0, 0], [0, 1, 0],
                                                                                 [0, 0, 1]]}}]}, "rotation"),
    ({"names": ["jawOpen"], "frames": [{"weights": [0.1], "pose": {"rotation": [[], [0.0]]}}]},
     "frames.0.pose.rotation"),
    ({"fps": -1, "names": ["jawOpen"], "frames": [{"weights": [0.1]}]}, "fps"),
])
def test_bad_takes_are_refused_naming_the_field(doc, needle):
    with pytest.raises(TakeError, match=None) as info:
        takes.from_dict(doc)
    assert needle in str(info.value)


def test_unreadable_files_name_the_file(tmp_path):
    bad = tmp_path / "w.json"
    bad.write_text("{not json")
    with pytest.raises(TakeError, match="w.json"):
        takes.read_json(bad)
    table = tmp_path / "w.csv"
    table.write_text("a,b\n1,2\n")
    with pytest.raises(TakeError, match="not a take CSV"):
        takes.read_csv(table)


def test_the_pages_generated_take_types_are_current():
    generated = REPO / "clients/web/src/take_format.ts"
    assert generated.read_text() == takes.typescript_module(), \
        "run: python -m magicmirror.formats.take > clients/web/src/take_format.ts"
