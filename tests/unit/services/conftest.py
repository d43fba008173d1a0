"""The gateway app in-process (TestClient) on a real embedded Redis (tests/unit/conftest.py), with two tenants."""

from __future__ import annotations

import io

import numpy as np
import pytest
from fastapi.testclient import TestClient
from PIL import Image

from services.common.settings import GatewaySettings, Limits
from services.gateway.app import create_app

KEYS = {"a": "unit-key-tenant-a-000000", "b": "unit-key-tenant-b-000000"}


@pytest.fixture
def make_client(redis_server, tmp_path):
    clients = []

    def make(**limits) -> TestClient:
        # Every request here comes from one address ("testclient"), and the isolation tests send
        # hundreds of bad keys on purpose: throttling is tested on its own (test_security.py).
        limits.setdefault("auth_failures_per_minute", 0)
        pixels = {"max_photo_pixels": limits.pop("max_photo_pixels")} if "max_photo_pixels" in limits else {}
        settings = GatewaySettings(
            redis_url=redis_server.url, data_dir=tmp_path / "data", env="development",
            api_keys=f"{KEYS['a']}:tenant-a,{KEYS['b']}:tenant-b",
            limits=Limits(**limits), web_dist=tmp_path / "no-web", **pixels,
        )
        client = TestClient(create_app(settings))
        client.__enter__()
        client.app.state.services.redis.flushall()
        clients.append(client)
        return client

    yield make
    for client in clients:
        client.__exit__(None, None, None)


@pytest.fixture
def client(make_client) -> TestClient:
    return make_client()


def png_bytes(image: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="PNG")
    return buf.getvalue()


def jpeg_bytes(image: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="JPEG", quality=90)
    return buf.getvalue()


def auth(tenant: str = "a") -> dict[str, str]:
    return {"X-API-Key": KEYS[tenant]}
