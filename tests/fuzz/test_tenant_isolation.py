"""Tenant isolation, every endpoint: for each operation of the published OpenAPI schema and the
live WebSocket, another tenant's ids answer 404 (4404) exactly like unknown ids, and no key or a
bad key answers 401 (4401). The owner's resources exist, answer 200 to the owner, and are
untouched afterwards. A new endpoint fails this test until it is added to the matrix.
"""

from __future__ import annotations

import pytest
from starlette.websockets import WebSocketDisconnect

from bench.testing_avatar import make_builtin_avatar
from magicmirror.proto_gen import live_pb2 as pb
from services.platform.jobs import Job, JobState
from tests.unit.services.conftest import auth, png_bytes

# Public /v1 endpoints: documentation with no tenant data, served without a key.
PUBLIC = {("GET", "/v1/live/proto"): "message ClientMessage"}
BAD_KEYS = {"no key": {}, "bad key": {"X-API-Key": "not-a-key-of-anyone-00000"},
            "empty key": {"X-API-Key": ""}}


@pytest.fixture
def owned(make_client, astronaut):
    """Tenant a's ready avatar with an asset, and a done job with an asset."""
    client = make_client(requests_per_minute=0)
    services = client.app.state.services
    avatar = make_builtin_avatar(services.redis, services.storage, "tenant-a")
    job = Job(kind="video.translate", tenant="tenant-a", avatar_id=avatar.avatar_id,
              state=JobState.done, result={"assets": ["weights.json"], "prefix": "jobs/j"})
    services.queue.jobs.save(job)
    services.storage.put_bytes("jobs/j/weights.json", b"{}")
    photo = png_bytes(astronaut)
    return client, {"avatar_id": avatar.avatar_id, "job_id": job.job_id, "photo": photo}


def requests(ids: dict) -> dict[tuple[str, str], dict]:
    """(method, schema path) -> the request (path with tenant a's ids, body) for every operation."""
    a, j = ids["avatar_id"], ids["job_id"]
    photos = [("photos", (f"p{i}.png", ids["photo"], "image/png")) for i in range(2)]
    video = [("video", ("v.mp4", b"\0" * 64, "video/mp4"))]
    take = {"names": ["jawOpen"], "frames": [{"weights": [0.5]}]}
    return {
        ("GET", "/v1/avatars"): {"path": "/v1/avatars"},
        ("POST", "/v1/avatars"): {"path": "/v1/avatars", "files": photos},
        ("GET", "/v1/avatars/{avatar_id}"): {"path": f"/v1/avatars/{a}", "id": True},
        ("DELETE", "/v1/avatars/{avatar_id}"): {"path": f"/v1/avatars/{a}", "id": True},
        ("PATCH", "/v1/avatars/{avatar_id}"): {"path": f"/v1/avatars/{a}", "json": {"name": "b's name"}, "id": True},
        ("GET", "/v1/limits"): {"path": "/v1/limits"},
        ("GET", "/v1/avatars/{avatar_id}/jobs"): {"path": f"/v1/avatars/{a}/jobs", "id": True},
        ("GET", "/v1/avatars/{avatar_id}/assets/{name}"):
            {"path": f"/v1/avatars/{a}/assets/blendshapes.npz", "id": True},
        ("POST", "/v1/avatars/{avatar_id}/videos"):
            {"path": f"/v1/avatars/{a}/videos", "files": video, "id": True},
        ("POST", "/v1/avatars/{avatar_id}/animation"):
            {"path": f"/v1/avatars/{a}/animation", "json": take, "id": True},
        ("POST", "/v1/photos/check"): {"path": "/v1/photos/check", "files": photos[:1]},
        ("POST", "/v1/live/tickets"): {"path": "/v1/live/tickets"},
        ("GET", "/v1/jobs/{job_id}"): {"path": f"/v1/jobs/{j}", "id": True},
        ("GET", "/v1/jobs/{job_id}/events"): {"path": f"/v1/jobs/{j}/events", "id": True},
        ("GET", "/v1/jobs/{job_id}/assets/{name}"):
            {"path": f"/v1/jobs/{j}/assets/weights.json", "id": True},
    }


def call(client, method: str, req: dict, headers: dict):
    return client.request(method, req["path"], files=req.get("files"), json=req.get("json"), headers=headers)


def test_every_endpoint_other_tenant_404_no_or_bad_key_401(owned):
    client, ids = owned
    matrix = requests(ids)
    spec = client.get("/openapi.json").json()
    v1 = {(m.upper(), p) for p, ops in spec["paths"].items() for m in ops if p.startswith("/v1/")}
    assert v1 == set(matrix) | set(PUBLIC), f"endpoints not in the matrix: {v1 ^ (set(matrix) | set(PUBLIC))}"
    for (method, path), needle in PUBLIC.items():  # documentation, the same for everyone
        reply = client.request(method, path)
        assert reply.status_code == 200 and needle in reply.text
    for (method, path), req in sorted(matrix.items(), key=lambda kv: kv[0][0] == "DELETE"):
        for what, headers in BAD_KEYS.items():
            reply = call(client, method, req, headers)
            assert reply.status_code == 401, (method, path, what, reply.status_code)
            assert "API key" in reply.json()["detail"]
        if req.get("id"):
            reply = call(client, method, req, auth("b"))
            assert reply.status_code == 404, (method, path, reply.status_code, reply.text)
            unknown = {**req, "path": req["path"].replace(ids["avatar_id"], "0" * 32)
                       .replace(ids["job_id"], "0" * 32)}
            assert call(client, method, unknown, auth("b")).json()["detail"].split(" ")[0] == \
                reply.json()["detail"].split(" ")[0]  # the same answer as for an unknown id
    # Tenant b saw nothing, changed nothing; tenant a still has everything.
    assert client.get("/v1/avatars", headers=auth("b")).json()["avatars"] == []
    mine = client.get(f"/v1/avatars/{ids['avatar_id']}", headers=auth("a"))
    assert mine.status_code == 200 and mine.json().get("name") != "b's name"
    assert client.get(f"/v1/avatars/{ids['avatar_id']}/assets/blendshapes.npz",
                      headers=auth("a")).status_code == 200
    assert client.get(f"/v1/jobs/{ids['job_id']}/assets/weights.json", headers=auth("a")).content == b"{}"


def _ws_refusal(client, url: str, headers: dict) -> tuple[int, str]:
    with client.websocket_connect(url, headers=headers) as ws:
        error = pb.ServerMessage.FromString(ws.receive_bytes()).error
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_bytes()
    assert error.fatal
    return closed.value.code, error.message


def test_live_websocket_other_tenant_4404_no_or_bad_key_4401(owned):
    client, ids = owned
    url = f"/v1/avatars/{ids['avatar_id']}/live"
    for what, headers in BAD_KEYS.items():
        code, message = _ws_refusal(client, url, headers)
        assert code == 4401 and "API key" in message, (what, code, message)
    assert _ws_refusal(client, url + "?key=not-a-key-of-anyone-00000", {})[0] == 4401
    ticket_b = client.post("/v1/live/tickets", headers=auth("b")).json()["ticket"]
    assert _ws_refusal(client, f"{url}?ticket={ticket_b}", {})[0] == 4404  # b's ticket, a's avatar
    code, message = _ws_refusal(client, url, auth("b"))
    assert code == 4404 and message == _ws_refusal(client, "/v1/avatars/" + "0" * 32 + "/live",
                                                   auth("b"))[1].replace("0" * 32, ids["avatar_id"])
