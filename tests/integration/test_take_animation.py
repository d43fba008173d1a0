"""A recorded take -> POST /v1/avatars/{id}/animation on the real gateway process -> an animated
GLB of the avatar's own rig: valid glTF, one key per frame, the ARKit target names, the take's
weights; other tenants 404, limits 413, bad takes 422."""

from __future__ import annotations

import json
import subprocess
import sys

import httpx
import numpy as np
import pytest

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.blendshapes import save_blendshapes
from magicmirror.facemodel.library import builtin_blendshapes
from magicmirror.formats.glb import FaceMesh, write_glb
from magicmirror.formats.gltf_builder import parse_glb, read_accessor
from magicmirror.formats.gltf_validation import validate_gltf, validator_available
from services.platform.avatars import Avatar, AvatarState, AvatarStore
from tests.integration.conftest import REPO, TENANTS


@pytest.fixture
def gateway_and_avatar(stack_factory, tmp_path):
    """A gateway (no worker needed) and tenant a's ready avatar with both rig GLBs as an avatar
    build writes them: regular.glb of the builtin model, and for caricature.glb the same rig
    widened (the route plays whichever rig the avatar has; the translator is tested elsewhere)."""
    stack = stack_factory(workers=0)
    rig = builtin_blendshapes()
    avatar = Avatar(tenant=TENANTS["a"], state=AvatarState.ready, face_model=rig.face_model,
                    blendshape_names=list(rig.names))
    staging = stack.storage.staging_dir(f"test-{avatar.avatar_id}")
    write_glb(staging / "regular.glb", FaceMesh(rig.b0, rig.triangles, rig.deltas, rig.names), "regular")
    wide = rig.b0 * np.array([1.3, 1.0, 1.0], np.float32)
    write_glb(staging / "caricature.glb", FaceMesh(wide, rig.triangles, rig.deltas * 1.5, rig.names), "caricature")
    save_blendshapes(rig, staging / "blendshapes.npz")  # what a take in another shape style is translated from
    avatar.assets = sorted(p.name for p in staging.iterdir())
    stack.storage.publish_folder(staging, f"avatars/{avatar.avatar_id}")
    AvatarStore(stack.r).create(avatar)
    return stack, avatar, rig


@pytest.fixture(scope="module")
def tracked_take(faces_dir, tmp_path_factory) -> dict:
    """`magicmirror track --out` on 60 frames of a real talking-face video."""
    out = tmp_path_factory.mktemp("take") / "weights.json"
    subprocess.run([sys.executable, "-m", "magicmirror.cli.main", "track",
                    str(faces_dir / "videos/liveportrait/d3.mp4"), "--avatar", "builtin",
                    "--out", str(out), "--max-frames", "60"], check=True, cwd=REPO, timeout=300)
    return json.loads(out.read_text())


def post(stack, avatar_id: str, body, tenant: str = "a", **kw) -> httpx.Response:
    return httpx.post(stack.url(f"/v1/avatars/{avatar_id}/animation"), json=body,
                      headers=stack.headers(tenant), timeout=60, **kw)


def test_a_tracked_take_becomes_a_valid_animated_glb_of_the_rig(gateway_and_avatar, tracked_take, tmp_path):
    stack, avatar, rig = gateway_and_avatar
    take = tracked_take
    assert take["names"] == list(APPLE_NAMES) and len(take["frames"]) == 60
    reply = post(stack, avatar.avatar_id, take)
    assert reply.status_code == 200, reply.text
    assert reply.headers["content-type"] == "model/gltf-binary"
    assert reply.headers["x-mm-rig"] == "caricature.glb"
    blob = reply.content
    assert blob[:4] == b"glTF"
    doc, binary = parse_glb(blob)
    assert doc["meshes"][0]["extras"]["targetNames"] == list(APPLE_NAMES)  # Apple's 52
    anim = doc["animations"][-1]
    times = read_accessor(doc, binary, anim["samplers"][0]["input"])
    weights = read_accessor(doc, binary, anim["samplers"][0]["output"]).reshape(len(times), -1)
    assert len(times) == 60 and times[0] == 0.0 and np.all(np.diff(times) > 0)
    np.testing.assert_allclose(times[-1], take["frames"][-1]["time"] - take["frames"][0]["time"], atol=1e-5)
    jaw = APPLE_NAMES.index("jawOpen")
    tracked = [(i, f) for i, f in enumerate(take["frames"]) if not f["lost"]]
    assert len(tracked) > 50
    np.testing.assert_allclose([weights[i, jaw] for i, _ in tracked],
                               [f["weights"][jaw] for _, f in tracked], atol=1e-6)
    assert np.ptp(weights[:, jaw]) > 0.02  # a talking face: the mouth moves in the animation
    assert [c["target"]["path"] for c in anim["channels"]] == ["weights", "rotation", "translation"]
    regular = post(stack, avatar.avatar_id, {**take, "rig": "regular"})
    assert regular.status_code == 200 and regular.headers["x-mm-rig"] == "regular.glb"
    # The live slider's strength: halfway between the regular and the caricature rig.
    half = post(stack, avatar.avatar_id, {**take, "strength": 0.5})
    assert half.status_code == 200 and half.headers["x-mm-rig"] == "caricature.glb at strength 0.5"
    base = {}
    for name, body in (("regular", regular.content), ("caricature", blob), ("half", half.content)):
        d, b = parse_glb(body)
        base[name] = read_accessor(d, b, d["meshes"][0]["primitives"][0]["attributes"]["POSITION"])
    assert np.abs(base["caricature"] - base["regular"]).max() > 0.005  # metres: the rigs differ
    np.testing.assert_allclose(base["half"], (base["regular"] + base["caricature"]) / 2, atol=1e-6)
    if validator_available():
        for name, body in (("take", blob), ("half", half.content)):
            path = tmp_path / f"{name}.glb"
            path.write_bytes(body)
            report = validate_gltf(path)
            assert report["issues"]["numErrors"] == 0, (name, report["issues"]["messages"])


def test_a_take_in_another_shape_style_is_played_on_a_rig_translated_in_it(gateway_and_avatar):
    stack, avatar, rig = gateway_and_avatar
    one = {"names": ["jawOpen"], "frames": [{"weights": [0.5]}]}
    meshes = {}
    for style in ("long_face", "wide_face"):
        reply = post(stack, avatar.avatar_id, {**one, "shape_style": style})
        assert reply.status_code == 200 and reply.headers["x-mm-rig"] == f"caricature.glb in {style}", reply.text
        d, b = parse_glb(reply.content)
        meshes[style] = read_accessor(d, b, d["meshes"][0]["primitives"][0]["attributes"]["POSITION"])
    height = {k: np.ptp(v[:, 1]) / np.ptp(v[:, 0]) for k, v in meshes.items()}
    assert height["long_face"] > height["wide_face"]  # the styles' own shapes, not the stored rig
    reply = post(stack, avatar.avatar_id, {**one, "shape_style": "cubist"})
    assert reply.status_code == 422 and "shape_style" in reply.json()["detail"]


def test_tenants_limits_and_bad_takes_answer_in_words(gateway_and_avatar):
    stack, avatar, rig = gateway_and_avatar
    one = {"names": ["jawOpen"], "frames": [{"weights": [0.5]}]}
    assert post(stack, avatar.avatar_id, one).status_code == 200
    other = post(stack, avatar.avatar_id, one, tenant="b")
    assert other.status_code == 404 and "no avatar" in other.json()["detail"]
    assert httpx.post(stack.url(f"/v1/avatars/{avatar.avatar_id}/animation"), json=one).status_code == 401
    many = {"names": ["jawOpen"], "frames": [{"weights": [0.1]}] * 9001}
    reply = post(stack, avatar.avatar_id, many)
    assert reply.status_code == 413 and "at most 9000" in reply.json()["detail"]
    huge = b'{"names": ["jawOpen"], "frames": [' + b'{"weights": [0.1]},' * 900_000 + b'{}]}'
    reply = httpx.post(stack.url(f"/v1/avatars/{avatar.avatar_id}/animation"), content=huge,
                       headers={**stack.headers("a"), "content-type": "application/json"}, timeout=60)
    assert reply.status_code == 413 and "16.0 MB" in reply.json()["detail"]
    cases = {
        "frames.1.weights: 2 values for 1 names": {
            "names": ["jawOpen"],
            "frames": [{"weights": [0.1]}, {"weights": [0.1, 0.2]}],
        },
        "'notAShape' is not an ARKit blendshape name": {"names": ["notAShape"], "frames": [{"weights": [0.1]}]},
        "all lost": {"names": ["jawOpen"], "frames": [{"lost": True, "weights": None}]},
        "frames.1.time": {
            "names": ["jawOpen"],
            "frames": [{"time": 0.5, "weights": [0.1]}, {"time": 0.5, "weights": [0.1]}],
        },
        "less than or equal to 1": {"names": ["jawOpen"], "frames": [{"weights": [1.5]}]},
        "strength: Input should be less than or equal to 2": {
            "names": ["jawOpen"],
            "strength": 3,
            "frames": [{"weights": [0.1]}],
        },
        "not a 3×3 rotation": {
            "names": ["jawOpen"],
            "frames": [{"weights": [0.1], "pose": {"rotation": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}}],
        },
        "pose.rotation": {
            "names": ["jawOpen"],
            "frames": [
                {
                    "weights": [0.1],  # ragged: found by schemathesis
                    "pose": {"rotation": [[], [0.0]]},
                }
            ],
        },
    }
    for needle, body in cases.items():
        reply = post(stack, avatar.avatar_id, body)
        assert reply.status_code == 422 and needle in reply.json()["detail"], (needle, reply.text)
    building = Avatar(tenant=TENANTS["a"], state=AvatarState.building, face_model=rig.face_model)
    AvatarStore(stack.r).create(building)
    reply = post(stack, building.avatar_id, one)
    assert reply.status_code == 409 and "not ready" in reply.json()["detail"]
