"""One video orchestrator: `magicmirror track` and the worker's video job give the same weights for
the same video (max difference ≤ 1e-6), and the job's outputs are the ones other apps take: the take
format with Apple's 52, an animated rig GLB with head rotation and translation, an H.264 preview."""

from __future__ import annotations

import json
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from magicmirror.cli.main import main
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.library import builtin_blendshapes
from magicmirror.formats.glb import FaceMesh, write_glb
from magicmirror.formats.gltf_builder import parse_glb
from magicmirror.formats.gltf_validation import validate_gltf, validator_available
from magicmirror.offline.preview import moov_before_mdat, probe_video
from magicmirror.settings import Settings
from services.platform.jobs import Job
from services.platform.storage import LocalStorage

FRAMES = 40


@pytest.fixture
def clip(faces_dir, tmp_path):
    """d3's first FRAMES frames (a talking face) as its own file."""
    from magicmirror.media.video import iter_frames

    path = tmp_path / "clip.mp4"
    writer = None
    for i, _, rgb in iter_frames(faces_dir / "videos/liveportrait/d3.mp4"):
        if i >= FRAMES:
            break
        if writer is None:
            writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25, (rgb.shape[1], rgb.shape[0]))
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()
    return path


def avatar_folder(folder):
    """An avatar as a build leaves it: blendshapes, avatar.json with a photo camera, both rigs."""
    from magicmirror.facemodel.blendshapes import save_blendshapes

    rig = builtin_blendshapes()
    folder.mkdir(parents=True)
    save_blendshapes(rig, folder / "blendshapes.npz")
    (folder / "avatar.json").write_text(json.dumps(
        {"views": [{"camera": {"K": [[700, 0, 256], [0, 700, 256], [0, 0, 1]], "width": 512}}]}))
    write_glb(folder / "regular.glb", FaceMesh(rig.b0, rig.triangles, rig.deltas, rig.names), "regular")
    write_glb(folder / "caricature.glb", FaceMesh(rig.b0 * 1.2, rig.triangles, rig.deltas, rig.names), "caricature")
    return folder


def run_video_job(storage: LocalStorage, avatar_id: str, video_key: str) -> dict:
    from services.worker.handlers.video import VideoHandler

    job = Job(kind="video.translate", tenant="t", avatar_id=avatar_id,
              args={"video": video_key, "avatar_id": avatar_id, "fps": 30.0, "frames": 0, "calibrate_at": 0.0})
    ctx = SimpleNamespace(job=job, storage=storage, avatars=SimpleNamespace(get=lambda _id: object()),
                          settings=Settings(),
                          progress=lambda *_: None, staging=lambda: storage.staging_dir(job.job_id, 0))
    result = VideoHandler().run(ctx)
    return {name: storage.local_path(f"jobs/{job.job_id}/{name}") for name in result["assets"]}


@pytest.mark.slow
def test_cli_and_video_job_give_the_same_weights(clip, tmp_path):
    storage = LocalStorage(tmp_path / "data")
    avatar = avatar_folder(tmp_path / "data" / "avatars" / "a1")
    storage.put_bytes("uploads/j1/video.mp4", clip.read_bytes())
    outputs = run_video_job(storage, "a1", "uploads/j1/video.mp4")
    cli_out = tmp_path / "cli.json"
    assert main(["track", str(clip), "--avatar", str(avatar), "--out", str(cli_out)]) == 0

    job_doc, cli_doc = json.loads(outputs["weights.json"].read_text()), json.loads(cli_out.read_text())
    assert job_doc["names"] == cli_doc["names"] == list(APPLE_NAMES)
    assert [f["lost"] for f in job_doc["frames"]] == [f["lost"] for f in cli_doc["frames"]]
    pairs = [(a, b) for a, b in zip(job_doc["frames"], cli_doc["frames"], strict=True) if not a["lost"]]
    assert len(pairs) >= FRAMES - 2
    diff = max(np.abs(np.subtract(a["weights"], b["weights"])).max() for a, b in pairs)
    assert diff <= 1e-6
    np.testing.assert_allclose([a["pose"]["rotation"] for a, _ in pairs], [b["pose"]["rotation"] for _, b in pairs],
                               atol=1e-6)
    assert job_doc["camera"] == cli_doc["camera"]  # the avatar's focal ratio on both paths

    # the job's GLB: the caricature rig with Apple's 52, weights + head rotation + translation
    doc, _ = parse_glb(outputs["caricature_animated.glb"].read_bytes())
    assert doc["meshes"][0]["extras"]["targetNames"] == list(APPLE_NAMES)
    assert [c["target"]["path"] for c in doc["animations"][-1]["channels"]] == ["weights", "rotation", "translation"]
    if validator_available():
        assert validate_gltf(outputs["caricature_animated.glb"])["issues"]["numErrors"] == 0
    # its weights.json, read as POST /animation reads a body, plays with a rotation channel
    from magicmirror.formats.glb_animation import animate_rig_glb
    from services.gateway.routes.animation import take_arrays
    from services.gateway.schemas import TakeIn

    times, weights, rotations, translations = take_arrays(TakeIn.model_validate(job_doc))
    posted, _ = parse_glb(animate_rig_glb((avatar / "caricature.glb").read_bytes(), times, weights, APPLE_NAMES,
                                          rotations, translations=translations))
    assert "rotation" in [c["target"]["path"] for c in posted["animations"][-1]["channels"]]
    assert probe_video(outputs["preview.mp4"]) == ("h264", "yuv420p")
    assert moov_before_mdat(outputs["preview.mp4"].read_bytes())
