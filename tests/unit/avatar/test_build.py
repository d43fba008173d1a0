"""Avatar builds on the fixture photo sets: acceptance figures and bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

from magicmirror.avatar import (
    BuildOptions,
    build_avatar,
    read_avatar_json,
    read_blendshapes,
    read_cameras,
)
from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.gltf_builder import parse_glb
from magicmirror.formats.gltf_validation import validate_gltf, validator_available
from magicmirror.settings import get_settings


def _photos(faces_dir: Path, name: str) -> list[Path]:
    return sorted((faces_dir / "multiview" / name).glob("*.png"))


def _pack_or_skip(name: str) -> str:
    from magicmirror.facemodel.library import load_face_model

    try:
        load_face_model(name, get_settings().ict_files())
    except InputError as exc:
        pytest.skip(f"face model {name} unavailable: {exc}")
    return name


@pytest.mark.slow
@pytest.mark.parametrize("photo_set", ["facegeo_S1_lab", "facegeo_S3_man_phone"])
@pytest.mark.parametrize("pack", ["builtin", "ict"])
def test_acceptance(faces_dir, tmp_path, photo_set, pack):
    out = tmp_path / "avatar"
    stages: dict[str, list[float]] = {}
    doc = build_avatar(
        _photos(faces_dir, photo_set),
        out,
        get_settings().installation(),
        BuildOptions(face_model=_pack_or_skip(pack)),
        progress=lambda s, f: stages.setdefault(s, []).append(f),
    )
    assert doc["refined"], doc["warnings"]
    assert doc["reprojection_error_iod_after"] <= 0.03
    assert doc["reprojection_error_iod_after"] < doc["reprojection_error_iod_before"]
    # Eqs. 2-3 make the views agree photometrically, not only at the landmarks
    assert doc["photo_consistency_after"] > doc["photo_consistency_before"] + 0.02
    assert set(stages) >= {"landmarks", "coarse_fit", "lighting", "refinement", "blendshapes", "write"}
    assert all(f == sorted(f) and 0.0 <= f[0] and f[-1] == 1.0 for f in stages.values())

    on_disk = read_avatar_json(out)
    assert on_disk == doc and on_disk["n_views"] == 6 and len(read_cameras(out)) == 6
    model = read_blendshapes(out)
    assert model.deltas.shape == (len(model.names), doc["n_vertices"], 3)
    assert doc["n_blendshapes"] == 52 and doc["blendshape_names"] == list(APPLE_NAMES)  # the export's names
    assert 0.0 <= model.albedo.min() and model.albedo.max() <= 1.0 and model.albedo.std() > 0.02

    scene = trimesh.load(out / "regular.glb")
    geom = list(scene.geometry.values())[0]
    assert len(geom.metadata["targetNames"]) >= 46
    gltf, _ = parse_glb((out / "regular.glb").read_bytes())
    # uv seams split vertices; sourceVertex maps each back onto the head's vertices, whose first
    # n_vertices are the model's (the face), the rest following the face (followIndex)
    extras = gltf["meshes"][0]["extras"]
    source = extras["sourceVertex"]
    assert gltf["meshes"][0]["name"] == "head" and extras["followFaceCount"] == doc["n_vertices"]
    assert len(source) == len(geom.vertices) and set(source) == set(range(doc["head"]["parts"]["head"]["vertices"]))
    assert [m["name"] for m in gltf["meshes"]] == ["head", "eye_L", "eye_R", "teeth", "tongue"]
    assert max(extras["followIndex"]) < doc["n_vertices"]
    assert doc["texture"]["fill_fraction"] >= 0.98
    assert len(gltf["meshes"][0]["primitives"][0]["targets"]) == len(geom.metadata["targetNames"])
    obj_lines = (out / "regular.obj").read_text().splitlines()
    assert sum(line.startswith("v ") for line in obj_lines) == doc["n_vertices"]
    assert len(trimesh.load(out / "regular.obj", force="mesh").faces) == doc["n_triangles"]
    if not validator_available():
        pytest.skip("glTF validator not installed (npm ci in tools/gltf-validate)")
    assert validate_gltf(out / "regular.glb")["issues"]["numErrors"] == 0


def _copy(src: Path, dst: Path) -> Path:
    shutil.copy(src, dst)
    return dst


def _assert_untouched(parent: Path, out: Path) -> None:
    assert not out.exists() or (out / "keep.txt").is_file()
    assert [p.name for p in parent.iterdir() if p.name.startswith(".")] == []  # no temporary folders left


@pytest.mark.parametrize("count", [1, 13])
def test_photo_count_is_checked_before_anything_runs(tmp_path, count):
    with pytest.raises(InputError, match="2 to 12"):
        build_avatar([tmp_path / f"{i}.png" for i in range(count)], tmp_path / "out", get_settings().installation())
    _assert_untouched(tmp_path, tmp_path / "out")


def test_photo_without_face_is_named_and_old_avatar_kept(faces_dir, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("previous avatar")
    blank = tmp_path / "wall.png"
    cv2.imwrite(str(blank), np.full((256, 256, 3), 180, np.uint8))
    photos = _photos(faces_dir, "facegeo_S3_man_phone")[:3] + [blank]
    with pytest.raises(InputError, match="^wall.png: no face"):
        build_avatar(photos, out, get_settings().installation(), BuildOptions(face_model="builtin"))
    _assert_untouched(tmp_path, out)


def test_photos_of_very_different_size_are_refused(faces_dir, tmp_path):
    photos = _photos(faces_dir, "facegeo_S1_lab")[:3] + _photos(faces_dir, "facegeo_S3_man_phone")[:1]
    with pytest.raises(InputError, match="^v1.png: 256×256"):
        build_avatar(photos, tmp_path / "out", get_settings().installation(), BuildOptions(face_model="builtin"))
    _assert_untouched(tmp_path, tmp_path / "out")


@pytest.mark.slow
def test_another_persons_photo_is_named(faces_dir, tmp_path):
    stranger = faces_dir / "multiview" / "photomaker_scarlett" / "scarlett_0.jpg"
    photos = _photos(faces_dir, "facegeo_S1_lab")[:5] + [stranger]
    with pytest.raises(InputError, match="^scarlett_0.jpg: the face does not match"):
        build_avatar(photos, tmp_path / "out", get_settings().installation(), BuildOptions(face_model="builtin"))
    _assert_untouched(tmp_path, tmp_path / "out")


def test_same_angle_warns_and_keeps_the_coarse_fit(faces_dir, tmp_path):
    src = _photos(faces_dir, "facegeo_S3_man_phone")[0]
    photos = [_copy(src, tmp_path / f"same{i}.png") for i in range(3)]
    doc = build_avatar(photos, tmp_path / "out", get_settings().installation(), BuildOptions(face_model="builtin"))
    assert not doc["refined"]
    assert any("same angle" in w for w in doc["warnings"])
    assert doc["reprojection_error_iod_after"] == doc["reprojection_error_iod_before"]
    assert (tmp_path / "out" / "regular.glb").is_file()


def test_same_angle_without_fixtures(astronaut, tmp_path):
    """The same check on scikit-image's astronaut (always available): one photo three times."""
    photos = []
    for i in range(3):
        photos.append(tmp_path / f"astro{i}.png")
        cv2.imwrite(str(photos[-1]), cv2.cvtColor(astronaut, cv2.COLOR_RGB2BGR))
    doc = build_avatar(photos, tmp_path / "out", get_settings().installation(), BuildOptions(face_model="builtin"))
    assert not doc["refined"] and any("same angle" in w for w in doc["warnings"])
    assert read_blendshapes(tmp_path / "out").deltas.shape == (53, 468, 3)
    assert oct((tmp_path / "out").stat().st_mode & 0o777) == oct(0o755)
