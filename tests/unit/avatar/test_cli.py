import json

import cv2

from magicmirror.cli.main import main


def test_cli_refuses_one_photo_with_exit_2(tmp_path, capsys):
    code = main(["avatar", "build", str(tmp_path / "a.png"), "--out", str(tmp_path / "out")])
    assert code == 2
    assert "2 to 12 photos" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_cli_builds_from_astronaut_copies(astronaut, tmp_path, capsys):
    photos = []
    for i in range(2):
        photos.append(str(tmp_path / f"a{i}.png"))
        cv2.imwrite(photos[-1], cv2.cvtColor(astronaut, cv2.COLOR_RGB2BGR))
    code = main(["avatar", "build", *photos, "--out", str(tmp_path / "out"), "--face-model", "builtin", "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out.strip().splitlines()[-1])
    assert summary["face_model"] == "builtin" and summary["n_blendshapes"] == 52
    assert "same angle" in captured.err  # two copies of one photo: coarse fit only, with a warning
    assert {p.name for p in (tmp_path / "out").iterdir()} >= {"avatar.json", "blendshapes.npz", "regular.glb",
                                                              "regular.mtl", "regular.obj", "regular.vrm"}


def test_cli_refuses_an_unknown_shape_style_before_reading_photos(tmp_path, capsys):
    code = main(["avatar", "build", str(tmp_path / "a.png"), str(tmp_path / "b.png"), "--out", str(tmp_path / "out"),
                 "--shape-style", "cubist"])
    assert code == 2
    assert "classic, long_face" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_cli_lists_the_shape_styles_as_json(capsys):
    assert main(["styles", "--json"]) == 0
    styles = json.loads(capsys.readouterr().out)["shape_styles"]
    assert [s["name"] for s in styles][:1] == ["classic"] and len(styles) >= 4
    assert all(s["description"] and s["gain"] > 1 for s in styles)
