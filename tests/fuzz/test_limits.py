"""docs/limits.md agrees with the settings, and every limit it lists is enforced by a test.

Each documented setting is read back through its environment variable (so the names in the doc
are the real ones) and its default compared with the doc. Limits with no enforcement test
elsewhere are tested here; ENFORCED says where each one is.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from bench.testing_avatar import make_builtin_avatar
from magicmirror.proto_gen import live_pb2 as pb
from services.common.settings import GatewaySettings, Limits, LiveLimits, env_names
from services.platform.avatars import AvatarState
from tests.unit.services.conftest import auth, png_bytes

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "limits.md"
ROW = re.compile(r"^\|[^|]+\|\s*`(MM_[A-Z_]+)`\s*\|\s*([0-9.]+)\s*\|", re.M)

# setting -> (test file, test function) that shows the limit is enforced.
ENFORCED = {
    "MM_LIMIT_MIN_PHOTOS": ("tests/unit/services/test_gateway_api.py", "test_photo_counts_and_options_are_checked"),
    "MM_LIMIT_MAX_PHOTOS": ("tests/unit/services/test_gateway_api.py", "test_photo_counts_and_options_are_checked"),
    "MM_LIMIT_MAX_PHOTO_BYTES": (
        "tests/unit/services/test_gateway_api.py",
        "test_byte_limits_per_photo_and_per_request",
    ),
    "MM_LIMIT_MAX_PHOTO_PIXELS": ("tests/fuzz/test_limits.py", "test_photo_pixel_limit_is_the_setting"),
    "MM_LIMIT_MAX_VIDEO_BYTES": ("tests/fuzz/test_limits.py", "test_video_bytes_and_pixels"),
    "MM_LIMIT_MAX_VIDEO_SECONDS": (
        "tests/unit/services/test_gateway_api.py",
        "test_video_limits_and_bad_videos_for_a_ready_avatar",
    ),
    "MM_LIMIT_MAX_VIDEO_PIXELS": ("tests/fuzz/test_limits.py", "test_video_bytes_and_pixels"),
    "MM_LIMIT_REQUESTS_PER_MINUTE": (
        "tests/unit/services/test_gateway_api.py",
        "test_rate_limit_per_key_answers_429_with_retry_after",
    ),
    "MM_LIMIT_AUTH_FAILURES_PER_MINUTE": (
        "tests/unit/services/test_security.py",
        "test_failed_keys_are_throttled_per_address_with_retry_after",
    ),
    "MM_LIVE_MAX_MESSAGE_BYTES": ("tests/fuzz/test_limits.py", "test_websocket_message_size_is_the_setting"),
    "MM_LIVE_MAX_WIDTH": ("tests/unit/live/test_wire.py", "test_frame_dimensions_over_limit"),
    "MM_LIVE_MAX_HEIGHT": ("tests/unit/live/test_wire.py", "test_frame_dimensions_over_limit"),
    "MM_LIVE_MAX_SESSIONS_PER_TENANT": (
        "tests/unit/services/test_live_reaping.py",
        "test_dropped_sessions_free_their_slots_and_tenants_do_not_starve",
    ),
    "MM_MAX_ATTEMPTS": (
        "tests/integration/faults/test_storage_failures.py",
        "test_disk_full_at_publish_fails_the_job_with_the_reason_after_its_retries",
    ),
    "MM_VISIBILITY_TIMEOUT_S": (
        "tests/integration/test_queue_faults.py",
        "test_worker_killed_mid_job_job_completes_on_a_new_worker",
    ),
}


def documented() -> dict[str, str]:
    return dict(ROW.findall(DOC.read_text()))


def settings_class(env: str):
    """(the settings class that reads env, its field)."""
    return env_names(GatewaySettings)[env]


def test_the_doc_lists_every_limit_with_its_real_default_and_name(monkeypatch):
    rows = documented()
    assert set(rows) == set(ENFORCED), set(rows) ^ set(ENFORCED)
    limit_fields = set(env_names(Limits)) | {"MM_LIMIT_MAX_PHOTO_PIXELS"}
    live_fields = {env for env in env_names(LiveLimits) if env.startswith("MM_LIVE_MAX_")}
    assert limit_fields | live_fields <= set(rows), "a limit in the settings is not documented"
    for env, default in rows.items():
        cls, field = settings_class(env)
        assert float(getattr(cls(), field)) == float(default), (env, getattr(cls(), field), default)
        monkeypatch.setenv(env, "7")
        assert float(getattr(cls(), field)) == 7.0, f"{env} does not set {cls.__name__}.{field}"
        monkeypatch.delenv(env)


def test_every_limit_has_an_enforcement_test():
    for env, (path, name) in ENFORCED.items():
        assert re.search(rf"^def {name}\(", (REPO / path).read_text(), re.M), f"{env}: {path}::{name}"


def test_photo_pixel_limit_is_the_setting(make_client, astronaut):
    client = make_client(max_photo_pixels=512 * 512 - 1)
    files = [("photos", (f"p{i}.png", png_bytes(astronaut), "image/png")) for i in range(2)]
    reply = client.post("/v1/avatars", files=files, headers=auth())
    assert reply.status_code == 422 and "512x512 = 262,144 pixels is over the limit of 262,143" \
        in reply.json()["detail"]
    client = make_client(max_photo_pixels=512 * 512)
    assert client.post("/v1/avatars", files=files, headers=auth()).status_code == 202


def _video(path: Path, width: int, height: int, frames: int = 5) -> bytes:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (width, height))
    for i in range(frames):
        writer.write(np.full((height, width, 3), i * 40, np.uint8))
    writer.release()
    return path.read_bytes()


def test_video_bytes_and_pixels(make_client, tmp_path):
    video = _video(tmp_path / "v.mp4", 128, 96)
    client = make_client(max_video_pixels=128 * 96 - 1, max_video_bytes=len(video) + 10)
    services = client.app.state.services
    avatar = make_builtin_avatar(services.redis, services.storage, "tenant-a", AvatarState.ready)
    url = f"/v1/avatars/{avatar.avatar_id}/videos"
    reply = client.post(url, files={"video": ("v.mp4", video, "video/mp4")}, headers=auth())
    assert reply.status_code == 413 and "128x96 is over 12287 pixels" in reply.json()["detail"]
    big = video + b"\0" * 20
    reply = client.post(url, files={"video": ("v.mp4", big, "video/mp4")}, headers=auth())
    assert reply.status_code == 413 and "larger than" in reply.json()["detail"]
    assert services.storage.staging_entries() == [] and services.storage.list("uploads") == []
    client = make_client(max_video_pixels=128 * 96, max_video_bytes=len(video))
    avatar = make_builtin_avatar(client.app.state.services.redis, client.app.state.services.storage,
                                 "tenant-a", AvatarState.ready)
    reply = client.post(f"/v1/avatars/{avatar.avatar_id}/videos",
                        files={"video": ("v.mp4", video, "video/mp4")}, headers=auth())
    assert reply.status_code == 202, reply.text


@pytest.fixture
def live_limit(monkeypatch):
    monkeypatch.setenv("MM_LIVE_MAX_MESSAGE_BYTES", "5000")
    return 5000


def test_websocket_message_size_is_the_setting(make_client, live_limit):
    client = make_client()
    services = client.app.state.services
    avatar = make_builtin_avatar(services.redis, services.storage, "tenant-a")
    buf = io.BytesIO()
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(buf, format="JPEG")
    jpeg = buf.getvalue()

    def frame(seq: int, padding: int) -> bytes:
        image = jpeg + b"\0" * padding
        return pb.ClientMessage(frame=pb.LiveFrame(seq=seq, image=image, width=8, height=8)).SerializeToString()

    small, large = frame(1, 100), frame(2, live_limit)
    assert len(small) < live_limit < len(large)
    with client.websocket_connect(f"/v1/avatars/{avatar.avatar_id}/live", headers=auth()) as ws:
        ws.send_bytes(large)
        errors = []
        while not errors:
            message = pb.ServerMessage.FromString(ws.receive_bytes())
            if message.WhichOneof("msg") == "error":
                errors.append(message.error)
        assert errors[0].code == pb.Error.TOO_LARGE and not errors[0].fatal
        assert f"over the limit of {live_limit:,}" in errors[0].message
