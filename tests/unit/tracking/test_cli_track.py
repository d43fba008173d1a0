import csv
import json

import cv2
import numpy as np
import pytest

from magicmirror.cli.main import main
from magicmirror.facemodel import load_builtin, save_blendshapes
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.tracking.calibration import blendshapes_from_face_model


def write_video(path, frames, fps=25):
    h, w = frames[0].shape[:2]
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for f in frames:
        out.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    out.release()
    return path


@pytest.fixture
def avatar_dir(tmp_path):
    d = tmp_path / "avatar"
    d.mkdir()
    save_blendshapes(blendshapes_from_face_model(load_builtin()), d / "blendshapes.npz")
    (d / "avatar.json").write_text(
        json.dumps({"views": [{"camera": {"K": [[800, 0, 256], [0, 800, 256], [0, 0, 1]], "width": 512}}]})
    )
    return d


@pytest.fixture
def face_leaves_video(faces_dir, tmp_path):
    """d18's first 45 frames with frames 15-29 replaced by an empty grey frame."""
    from magicmirror.media.video import iter_frames

    frames = [rgb for i, _, rgb in iter_frames(faces_dir / "videos/liveportrait/d18.mp4") if i < 45]
    for i in range(15, 30):
        frames[i] = np.full_like(frames[i], 128)
    return write_video(tmp_path / "leaves.mp4", frames)


def test_face_leaves_and_returns(face_leaves_video, avatar_dir, tmp_path):
    out, table = tmp_path / "w.json", tmp_path / "w.csv"
    rc = main(["track", str(face_leaves_video), "--avatar", str(avatar_dir), "--out", str(out), "--csv", str(table)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["fps"] == pytest.approx(25) and doc["names"] == list(APPLE_NAMES)
    assert doc["format"] == "magicmirror.take" and doc["calibration"]["frames"] >= 5
    frames = doc["frames"]
    assert [f["index"] for f in frames] == list(range(45))
    lost = [f["index"] for f in frames if f["lost"]]
    assert set(range(16, 30)) <= set(lost) <= set(range(14, 31))  # the blank frames, within a frame
    back = [f for f in frames[31:] if not f["lost"]]
    assert len(back) == 14 and all(f["error_iod"] < 0.05 for f in back)
    assert all(len(f["weights"]) == 52 and 0 <= min(f["weights"]) and max(f["weights"]) <= 1 for f in back)
    assert doc["camera"]["K"][0][0] == pytest.approx(800 / 512 * 480)  # focal from the avatar's cameras
    rows = list(csv.DictReader(table.open()))
    assert len(rows) == 45 and rows[20]["lost"] == "1" and rows[40]["lost"] == "0"
    assert abs(float(rows[40]["yaw_deg"])) < 30


def test_video_without_a_face_exits_2_and_lists_lost_frames(tmp_path, capsys):
    frames = [np.full((240, 320, 3), 40 + 5 * i, np.uint8) for i in range(8)]
    video = write_video(tmp_path / "noface.mp4", frames)
    out = tmp_path / "w.json"
    assert main(["track", str(video), "--avatar", "builtin", "--out", str(out)]) == 2
    assert "no face" in capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert len(doc["frames"]) == 8 and all(f["lost"] and f["weights"] is None for f in doc["frames"])


@pytest.mark.parametrize("damage", ["no_json", "bad_json", "bad_npz", "not_a_folder"])
def test_corrupt_avatar_exits_2(damage, avatar_dir, tmp_path, capsys):
    video = write_video(tmp_path / "v.mp4", [np.zeros((64, 64, 3), np.uint8)] * 3)
    if damage == "no_json":
        (avatar_dir / "avatar.json").unlink()
    elif damage == "bad_json":
        (avatar_dir / "avatar.json").write_text("{not json")
    elif damage == "bad_npz":
        (avatar_dir / "blendshapes.npz").write_bytes(b"PK\x03\x04 truncated")
    target = tmp_path / "missing" if damage == "not_a_folder" else avatar_dir
    assert main(["track", str(video), "--avatar", str(target), "--out", str(tmp_path / "w.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
    assert not (tmp_path / "w.json").exists()


def test_unreadable_video_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video")
    assert main(["track", str(bad), "--avatar", "builtin", "--out", str(tmp_path / "w.json")]) == 2
    assert "error: " in capsys.readouterr().err
