"""`magicmirror landmarks`: the JSON it writes, its overlays, and exit 2 with a message on bad input."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from magicmirror.cli.main import main


@pytest.fixture(scope="module")
def astronaut_png(tmp_path_factory, astronaut):
    path = tmp_path_factory.mktemp("in") / "astronaut.png"
    cv2.imwrite(str(path), cv2.cvtColor(astronaut, cv2.COLOR_RGB2BGR))
    return path


def _check_face(face, width, height):
    assert set(face) == {"score", "bbox", "landmarks", "pose"}
    lm = np.asarray(face["landmarks"])
    assert lm.shape == (468, 3)
    assert (lm[:, 0] >= 0).all() and (lm[:, 0] <= width).all() and (lm[:, 1] <= height).all()
    x0, y0, x1, y1 = face["bbox"]
    assert x0 < x1 and y0 < y1
    R = np.asarray(face["pose"]["rotation"])
    assert R.shape == (3, 3) and np.allclose(R @ R.T, np.eye(3), atol=1e-4)
    assert len(face["pose"]["translation"]) == 3 and face["pose"]["translation"][2] > 0


def test_image_to_json_and_overlay(astronaut_png, tmp_path, capsys):
    out, overlay = tmp_path / "out.json", tmp_path / "overlay.png"
    assert main(["landmarks", str(astronaut_png), "--json", str(out), "--overlay", str(overlay)]) == 0
    doc = json.loads(out.read_text())
    assert set(doc) == {"width", "height", "frames"}
    assert (doc["width"], doc["height"]) == (512, 512)
    assert len(doc["frames"]) == 1 and doc["frames"][0]["index"] == 0
    assert set(doc["frames"][0]) == {"index", "faces"}
    faces = doc["frames"][0]["faces"]
    assert len(faces) == 1
    _check_face(faces[0], 512, 512)
    drawn = cv2.imread(str(overlay))
    assert drawn.shape == (512, 512, 3)
    assert "1 face(s)" in capsys.readouterr().out


def test_video_to_json_and_mp4_overlay(astronaut, tmp_path):
    clip = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(clip), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (512, 512))
    bgr = cv2.cvtColor(astronaut, cv2.COLOR_RGB2BGR)
    for i in range(6):
        writer.write(np.roll(bgr, 4 * i, axis=1))
    writer.release()
    out, overlay = tmp_path / "clip.json", tmp_path / "preview.mp4"
    assert main(["landmarks", str(clip), "--json", str(out), "--overlay", str(overlay)]) == 0
    doc = json.loads(out.read_text())
    assert [f["index"] for f in doc["frames"]] == list(range(6))
    for frame in doc["frames"]:
        assert len(frame["faces"]) == 1
        _check_face(frame["faces"][0], 512, 512)
    noses = [frame["faces"][0]["landmarks"][1][0] for frame in doc["frames"]]
    np.testing.assert_allclose(np.diff(noses), 4.0, atol=1.5)
    cap = cv2.VideoCapture(str(overlay))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 6
    cap.release()


def test_no_face_is_an_empty_list(tmp_path):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((100, 120, 3), 200, np.uint8))
    out = tmp_path / "blank.json"
    assert main(["landmarks", str(blank), "--json", str(out)]) == 0
    assert json.loads(out.read_text())["frames"] == [{"index": 0, "faces": []}]


def _bad_inputs(tmp_path, astronaut_png):
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image" * 50)
    cut = tmp_path / "cut.png"
    cut.write_bytes(astronaut_png.read_bytes()[:5000])
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    bad_video = tmp_path / "bad.mp4"
    bad_video.write_bytes(b"\x00\x00\x00\x18ftypmp42" + b"\x00" * 500)
    return {
        "junk": ([str(junk)], "neither an image nor a video"),
        "truncated": ([str(cut)], "truncated or corrupt"),
        "empty": ([str(empty)], "empty"),
        "missing": ([str(tmp_path / "nope.png")], "no such file"),
        "bad video": ([str(bad_video)], "bad.mp4"),
        "overlay kind": ([str(astronaut_png), "--overlay", str(tmp_path / "x.mp4")], "must end in .png"),
    }


@pytest.mark.parametrize("case", ["junk", "truncated", "empty", "missing", "bad video", "overlay kind"])
def test_bad_input_exits_2_with_a_message(case, tmp_path, astronaut_png, capsys):
    args, message = _bad_inputs(tmp_path, astronaut_png)[case]
    out = tmp_path / "out.json"
    assert main(["landmarks", *args, "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_bomb_exits_2(tmp_path, capsys, monkeypatch):
    from magicmirror.settings import get_settings

    monkeypatch.setenv("MM_LIMIT_MAX_PHOTO_PIXELS", "1000")
    get_settings.cache_clear()
    try:
        big = tmp_path / "big.png"
        cv2.imwrite(str(big), np.zeros((40, 40, 3), np.uint8))
        assert main(["landmarks", str(big), "--json", str(tmp_path / "o.json")]) == 2
        assert "over the limit of 1,000" in capsys.readouterr().err
    finally:
        monkeypatch.delenv("MM_LIMIT_MAX_PHOTO_PIXELS")
        get_settings.cache_clear()
