"""What the web app needs from the gateway: avatar names (PATCH), the limits, and API docs served
from local assets (no CDN)."""

from __future__ import annotations

import re

import pytest

from tests.unit.services.conftest import auth, png_bytes


@pytest.fixture
def avatar_id(client, astronaut):
    photos = [("photos", (f"p{i}.png", png_bytes(astronaut), "image/png")) for i in range(2)]
    reply = client.post("/v1/avatars", files=photos, headers=auth())
    assert reply.status_code == 202, reply.text
    return reply.json()["avatar_id"]


def test_patch_names_an_avatar_for_its_owner_only(client, avatar_id):
    assert client.get(f"/v1/avatars/{avatar_id}", headers=auth()).json()["name"] is None
    reply = client.patch(f"/v1/avatars/{avatar_id}", json={"name": "  Grandpa  "}, headers=auth())
    assert reply.status_code == 200, reply.text
    assert reply.json()["name"] == "Grandpa"
    assert client.get("/v1/avatars", headers=auth()).json()["avatars"][0]["name"] == "Grandpa"
    assert client.get(f"/v1/avatars/{avatar_id}", headers=auth()).json()["state"] == "building"
    assert client.patch(f"/v1/avatars/{avatar_id}", json={"name": "x"}, headers=auth("b")).status_code == 404
    assert client.patch(f"/v1/avatars/{avatar_id}", json={"name": ""}, headers=auth()).json()["name"] is None


@pytest.mark.parametrize("body", [{"name": "a" * 81}, {"name": "two\nlines"}, {"state": "ready"}])
def test_patch_refuses_long_names_control_characters_and_other_fields(client, avatar_id, body):
    reply = client.patch(f"/v1/avatars/{avatar_id}", json=body, headers=auth())
    assert reply.status_code == 422, reply.text
    assert client.get(f"/v1/avatars/{avatar_id}", headers=auth()).json()["state"] == "building"


def test_limits_are_the_settings_and_need_a_key(make_client):
    client = make_client(min_photos=2, max_photos=12)
    assert client.get("/v1/limits").status_code == 401
    limits = client.get("/v1/limits", headers=auth()).json()
    assert (limits["min_photos"], limits["max_photos"]) == (2, 12)
    assert "Limits" in client.get("/openapi.json").json()["components"]["schemas"]


@pytest.mark.parametrize("page, script", [("/docs", "swagger-ui-bundle.js"), ("/redoc", "redoc.standalone.js")])
def test_docs_pages_load_only_local_assets_and_no_inline_script(client, page, script):
    html = client.get(page).text
    urls = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert f"/docs/assets/{script}" in urls
    assert all(u.startswith("/") and not u.startswith("//") for u in urls), urls
    assert not re.search(r"<script>|<style|style=", html), "inline script or style breaks a self-only CSP"
    for url in urls:
        reply = client.get(url)
        assert reply.status_code == 200 and len(reply.content) > 100, url


def test_the_served_docs_scripts_name_no_other_host(client):
    for script in ("swagger-ui-bundle.js", "redoc.standalone.js"):
        text = client.get(f"/docs/assets/{script}").text
        assert "cdn.redoc.ly/redoc/logo" not in text and "fonts.googleapis.com" not in text, script


def test_docs_assets_are_a_fixed_list(client):
    assert client.get("/docs/assets/..%2F..%2Fapp.py").status_code == 404
    assert client.get("/docs/assets/core.py").status_code == 404


def test_the_launcher_prints_a_signed_in_link_with_the_key_in_the_fragment():
    from services.launcher import startup_banner

    key = "made-for-this-folder-0123456789"
    banner = startup_banner("http://127.0.0.1:8000", key, ["gateway"])
    assert f"http://127.0.0.1:8000/#key={key}" in banner
    assert "#key=" not in startup_banner("http://127.0.0.1:8000", None, ["gateway"])
