"""Session leases on a real Redis: one owner at a time, expiry, renewal, release."""

from __future__ import annotations

import time

import pytest

from magicmirror.infra.connection import connect
from magicmirror.infra.redis_server import EmbeddedRedis
from magicmirror.live import bus
from magicmirror.live.ownership import Leases, LeaseTiming


@pytest.fixture
def r(tmp_path):
    with EmbeddedRedis(tmp_path / "redis") as server:
        client = connect(server.url, decode_responses=False)
        yield client
        client.close()


def register(r, sid: str) -> None:
    bus.create_session(r, bus.SessionInfo(sid, "avatar", "tenant", "/x/blendshapes.npz", 2, "inline", 0))


def test_only_one_instance_wins_a_claim(r):
    register(r, "s1")
    a, b = Leases(r, "a"), Leases(r, "b")
    assert a.unowned() == ["s1"]
    assert a.claim("s1") is True
    assert b.claim("s1") is False
    assert a.unowned() == [] and b.holder("s1") == "a"


def test_lease_expires_unless_renewed(r):
    register(r, "s1")
    timing = LeaseTiming(lease_s=0.3)
    a, b = Leases(r, "a", timing=timing), Leases(r, "b", timing=timing)
    assert a.claim("s1")
    for _ in range(4):  # renewing keeps it past several lease lengths
        time.sleep(0.15)
        assert a.renew(["s1"]) == {"s1": True}
    time.sleep(0.45)  # a dies: no renewal
    assert b.unowned() == ["s1"] and b.claim("s1")
    assert a.renew(["s1"]) == {"s1": False}  # a's late renewal does not steal it back
    assert b.holder("s1") == "b"


def test_release_and_deleted_sessions(r):
    register(r, "s1")
    a, b = Leases(r, "a"), Leases(r, "b")
    a.claim("s1")
    b.release("s1")  # not b's: no effect
    assert a.holder("s1") == "a"
    a.release("s1")
    assert a.holder("s1") is None
    a.claim("s1")
    bus.delete_session(r, "s1")
    assert a.renew(["s1"]) == {"s1": False} and a.unowned() == []


def test_roles_hold_separate_leases(r):
    register(r, "s1")
    tracking, translation = Leases(r, "t1", "tracking"), Leases(r, "x1", "translation")
    assert tracking.claim("s1") and translation.claim("s1")
    assert tracking.holder("s1") == "t1" and translation.holder("s1") == "x1"
