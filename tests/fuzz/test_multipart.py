"""Hostile multipart uploads to every upload endpoint (photos, photo check, video): malformed
bodies, odd boundaries, hostile file names and part headers, mutated images. The gateway answers
4xx (or accepts a body that happens to be valid), never 5xx; what it refuses leaves nothing in
storage or Redis; what it accepts is stored under safe names."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from bench.testing_avatar import make_builtin_avatar
from tests.fuzz.test_decoders import SEEDS, mutated
from tests.unit.services.conftest import auth

FUZZ = settings(max_examples=60, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _photo() -> bytes:
    rng = np.random.default_rng(3)
    buf = io.BytesIO()
    Image.fromarray((rng.random((80, 96, 3)) * 255).astype(np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


GOOD = _photo()
names = st.one_of(st.sampled_from(["a.png", "../../etc/passwd", "..", "", "x" * 300, "a\x00b.png",
                                   "photo.PNG", "dir/../../b.jpg", "é😀.jpg", "a.png\r\nX-Evil: 1"]),
                  st.text(max_size=40))
contents = st.one_of(st.just(GOOD), mutated(SEEDS), st.binary(max_size=512))
fields = st.sampled_from(["photos", "photo", "video", "style", "seed", "face_model", "texture_size",
                          "photos[]", ""])


@st.composite
def parts(draw) -> list[tuple[str, str | None, str, bytes]]:
    """[(field name, file name or None for a plain field, content type, bytes)]"""
    out = []
    for _ in range(draw(st.integers(0, 14))):
        field = draw(fields)
        as_file = draw(st.booleans())
        out.append((field, draw(names) if as_file else None,
                    draw(st.sampled_from(["image/png", "image/jpeg", "text/plain", "video/mp4",
                                          "application/octet-stream", "x/\"y"])),
                    draw(contents) if as_file else draw(st.text(max_size=30)).encode()))
    return out


def encode(body_parts, boundary: bytes) -> bytes:
    chunks = []
    for field, filename, ctype, data in body_parts:
        disp = f'form-data; name="{field}"'
        if filename is not None:
            disp += f'; filename="{filename}"'
        chunks.append(b"--" + boundary + b"\r\n" + f"Content-Disposition: {disp}\r\n".encode(
            "utf-8", "surrogatepass") + f"Content-Type: {ctype}\r\n\r\n".encode() + data + b"\r\n")
    return b"".join(chunks) + b"--" + boundary + b"--\r\n"


def leftovers(client) -> tuple[list[str], list[str]]:
    services = client.app.state.services
    keys = sorted(k for k in services.redis.keys("mm:*") if not k.startswith("mm:rate:"))
    return keys, services.storage.list("uploads") + services.storage.staging_entries()


def post(client, path: str, body: bytes, content_type: str):
    return client.post(path, content=body,
                       headers={**auth(), "Content-Type": content_type.encode("latin-1")})


def endpoints(client) -> list[str]:
    services = client.app.state.services
    avatar = make_builtin_avatar(services.redis, services.storage, "tenant-a")
    return ["/v1/avatars", "/v1/photos/check", f"/v1/avatars/{avatar.avatar_id}/videos"]


def check_reply(client, reply, before) -> None:
    assert reply.status_code < 500, reply.text
    assert isinstance(reply.json(), dict)
    if reply.status_code >= 400:
        assert reply.json()["detail"]
        assert leftovers(client) == before, "a refused upload left something behind"
    elif reply.status_code == 202 and "avatar_id" in reply.json():
        stored = client.app.state.services.storage.list(f"uploads/{reply.json()['job_id']}")
        assert stored and all(s.rsplit("/", 1)[1].startswith("photo_") for s in stored), stored


@FUZZ
@given(body_parts=parts(), boundary=st.sampled_from([b"xYz", b"-", b"a" * 70, b"\xff\xfe", b"b b"]),
       which=st.integers(0, 2), cut=st.integers(0, 200))
def test_structured_multipart(make_client, bounded_memory, body_parts, boundary, which, cut):
    client = _client(make_client)
    path = client._fuzz_paths[which]
    before = leftovers(client)
    body = encode(body_parts, boundary)
    if cut:
        body = body[: max(0, len(body) - cut)]  # a truncated body, its end boundary lost
    ctype = f"multipart/form-data; boundary={boundary.decode('latin-1')}"
    check_reply(client, post(client, path, body, ctype), before)


@FUZZ
@given(body=st.binary(max_size=3000),
       ctype=st.sampled_from(["multipart/form-data; boundary=xYz", "multipart/form-data",
                              "multipart/form-data; boundary=", "application/json",
                              "application/x-www-form-urlencoded", "text/plain", "multipart/mixed; boundary=a"]),
       which=st.integers(0, 2))
def test_raw_bodies(make_client, bounded_memory, body, ctype, which):
    client = _client(make_client)
    before = leftovers(client)
    check_reply(client, post(client, client._fuzz_paths[which], body, ctype), before)


_CLIENTS: dict[int, object] = {}


def _client(make_client):
    """One app per test function (hypothesis runs many examples on the same fixture)."""
    key = id(make_client)
    if key not in _CLIENTS:
        _CLIENTS.clear()
        client = make_client(requests_per_minute=0)
        client._fuzz_paths = endpoints(client)
        _CLIENTS[key] = client
    return _CLIENTS[key]
