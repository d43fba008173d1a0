"""Acceptance: an offline video job through the SDK produces per-frame weights (JSON, CSV), an
animated GLB that passes the glTF validator (when installed) and a side-by-side MP4 preview."""

from __future__ import annotations

import json

import cv2
import httpx
import numpy as np
import pytest

from clients.python import MagicMirrorClient
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.gltf_builder import parse_glb, read_accessor
from magicmirror.offline.preview import moov_before_mdat, probe_video
from tests.integration.conftest import API_KEYS


@pytest.mark.slow
def test_video_job_outputs_weights_animated_glb_and_preview(stack, faces_dir, tmp_path):
    photos = sorted((faces_dir / "multiview" / "facegeo_S1_lab").glob("*.png"))
    video = faces_dir / "videos" / "liveportrait" / "d3.mp4"  # 11.8 s, the acceptance asks >= 10 s
    if not photos or not video.is_file():
        pytest.skip("facegeo_S1_lab or liveportrait/d3.mp4 missing")
    cap = cv2.VideoCapture(str(video))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    assert frames / cap.get(cv2.CAP_PROP_FPS) >= 10.0
    with MagicMirrorClient(stack.url(), API_KEYS["a"]) as mm:
        built = mm.create_avatar(photos, style="none", face_model="builtin")
        mm.wait_job(built["job_id"], timeout_s=180)
        job = mm.create_video_job(built["avatar_id"], video)
        done = mm.wait_job(job["job_id"], timeout_s=300)
        assert set(done["assets"]) == {"weights.json", "weights.csv", "caricature_animated.glb", "preview.mp4"}
        paths = {p.name: p for p in mm.download_job_assets(job["job_id"], tmp_path)}
    doc = json.loads(paths["weights.json"].read_text())
    names = doc["names"]
    assert names == list(APPLE_NAMES) and doc["format"] == "magicmirror.take"
    assert len(doc["frames"]) == frames
    assert all(0.0 <= w <= 1.0 for f in doc["frames"] if not f["lost"] for w in f["weights"])
    assert sum(f["lost"] for f in doc["frames"]) < frames * 0.1
    jaw = [f["weights"][names.index("jawOpen")] for f in doc["frames"] if not f["lost"]]
    assert max(jaw) - min(jaw) > 0.05  # a talking face opens its mouth
    from magicmirror.formats import take as takes
    from magicmirror.translation.avatar import read_weights_json

    weights, fps = read_weights_json(paths["weights.json"], tuple(names))  # `magicmirror translate` reads it
    assert weights.shape == (frames, len(names)) and fps == doc["fps"]
    from_csv = takes.read_csv(paths["weights.csv"])
    np.testing.assert_allclose(from_csv.weights, takes.read_json(paths["weights.json"]).weights, atol=1e-6)
    doc_glb, binary = parse_glb(paths["caricature_animated.glb"].read_bytes())
    assert doc_glb["meshes"][0]["extras"]["targetNames"] == list(APPLE_NAMES)
    anim = doc_glb["animations"][-1]
    # every part of the whole head plays its morph weights; the head node turns and moves
    paths_by_node = {(c["target"]["node"], c["target"]["path"]) for c in anim["channels"]}
    root = doc_glb["scenes"][0]["nodes"][0]
    assert {(root, "weights"), (root, "rotation"), (root, "translation")} <= paths_by_node
    assert {path for _, path in paths_by_node} == {"weights", "rotation", "translation"}
    assert len(read_accessor(doc_glb, binary, anim["samplers"][0]["input"])) == frames
    from magicmirror.formats.gltf_validation import validate_gltf, validator_available

    if validator_available():
        assert validate_gltf(paths["caricature_animated.glb"])["issues"]["numErrors"] == 0
    # the job's own weights.json, posted to /animation: a GLB with the head's rotation
    reply = httpx.post(stack.url(f"/v1/avatars/{built['avatar_id']}/animation"), json=doc,
                       headers=stack.headers("a"), timeout=120)
    assert reply.status_code == 200, reply.text
    posted, _ = parse_glb(reply.content)
    assert "rotation" in [c["target"]["path"] for c in posted["animations"][-1]["channels"]]
    assert probe_video(paths["preview.mp4"]) == ("h264", "yuv420p")
    assert moov_before_mdat(paths["preview.mp4"].read_bytes())
    cap = cv2.VideoCapture(str(paths["preview.mp4"]))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == frames
    ok, first = cap.read()
    assert ok and first.shape[0] == 360 and first.shape[1] > 360
