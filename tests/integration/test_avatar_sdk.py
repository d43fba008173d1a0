"""Acceptance: photos through the SDK → build job → done with progress events → assets load;
and the same build survives its worker being killed mid-build."""

from __future__ import annotations

import json
import time

import cv2
import pytest
import trimesh

from clients.python import ApiError, MagicMirrorClient
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.gltf_builder import parse_glb
from tests.integration.conftest import API_KEYS


@pytest.fixture
def lab_photos(faces_dir):
    photos = sorted((faces_dir / "multiview" / "facegeo_S1_lab").glob("*.png"))
    if len(photos) < 2:
        pytest.skip("facegeo_S1_lab photos not found")
    return photos


def test_upload_through_the_sdk_builds_an_avatar_whose_assets_load(stack, lab_photos, tmp_path):
    with MagicMirrorClient(stack.url(), API_KEYS["a"]) as mm:
        created = mm.create_avatar(lab_photos, style="random", seed=3, face_model="builtin",
                                   texture_size=512)
        events = []
        job = mm.wait_job(created["job_id"], on_event=events.append, timeout_s=180)
        assert job["state"] == "done" and job["attempts"] == 1
        stages = [e["stage"] for e in events]
        for stage in ("queued", "landmarks", "coarse_fit", "refinement", "blendshapes", "done"):
            assert stage in stages, stages
        progress = [e["progress"] for e in events]
        assert progress == sorted(progress) and progress[-1] == 1.0
        avatar = mm.get_avatar(created["avatar_id"])
        assert avatar["state"] == "ready"
        assert {"regular.glb", "regular.vrm", "avatar.json", "blendshapes.npz"} <= set(avatar["assets"])
        if "caricature.glb" in avatar["assets"]:
            assert "caricature.vrm" in avatar["assets"]
        assert avatar["blendshape_names"] == list(APPLE_NAMES)
        paths = {p.name: p for p in mm.download_avatar_assets(created["avatar_id"], tmp_path / "out")}
        mesh = trimesh.load(paths["regular.glb"], force="mesh")
        assert len(mesh.vertices) >= 468 and len(mesh.faces) > 800
        if "texture.png" in paths:  # the texture stage is installed: the GLB carries it
            texture = cv2.imread(str(paths["texture.png"]))
            assert texture is not None and texture.shape[:2] == (512, 512)
            assert mesh.visual.kind == "texture" and mesh.visual.uv.shape == (len(mesh.vertices), 2)
        vrm, _ = parse_glb(paths["regular.vrm"].read_bytes())  # VRM 1.0 through the assets API
        assert vrm["extensions"]["VRMC_vrm"]["specVersion"] == "1.0"
        doc = json.loads(paths["avatar.json"].read_text())
        assert doc["n_views"] == len(lab_photos)
        assert [a["avatar_id"] for a in mm.list_avatars()] == [created["avatar_id"]]
    with MagicMirrorClient(stack.url(), API_KEYS["b"]) as other:
        with pytest.raises(ApiError) as err:
            other.get_avatar(created["avatar_id"])
        assert err.value.status == 404
    assert stack.storage.staging_entries() == []
    assert stack.storage.list(f"avatars/{created['avatar_id']}")


def test_worker_killed_mid_build_the_avatar_completes_on_a_new_worker(stack_factory, lab_photos):
    stack = stack_factory(workers=1)
    worker = stack.processes[-1]
    with MagicMirrorClient(stack.url(), API_KEYS["a"]) as mm:
        created = mm.create_avatar(lab_photos, style="none", face_model="builtin", texture_size=512)
        deadline = time.monotonic() + 60
        while mm.get_job(created["job_id"])["stage"] not in ("coarse_fit", "lighting", "refinement",
                                                             "blendshapes", "write"):
            assert time.monotonic() < deadline, stack.logs()
            time.sleep(0.02)
        worker.kill()
        assert mm.get_avatar(created["avatar_id"])["state"] == "building"
        stack.start_worker()
        job = mm.wait_job(created["job_id"], timeout_s=180)
        assert job["state"] == "done" and job["attempts"] == 2
        avatar = mm.get_avatar(created["avatar_id"])
        assert avatar["state"] == "ready" and "regular.glb" in avatar["assets"]
        glb = mm.avatar_asset(created["avatar_id"], "regular.glb")
        assert glb[:4] == b"glTF"
    assert stack.storage.staging_entries() == []
