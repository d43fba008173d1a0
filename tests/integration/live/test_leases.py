"""Session leases on a real Redis: one owner at a time, expiry, renewal, release."""

from __future__ import annotations

import time

import pytest

from services.platform import bus
from services.platform.connection import connect
from services.platform.ownership import Leases, LeaseTiming
from services.platform.redis_server import EmbeddedRedis

S1 = "1" * 32  # a session id: 32 hex characters, as infra.keys requires


@pytest.fixture
def r(tmp_path):
    with EmbeddedRedis(tmp_path / "redis") as server:
        client = connect(server.url, decode_responses=False)
        yield client
        client.close()


def register(r, sid: str) -> None:
    bus.create_session(r, bus.SessionInfo(sid, "avatar", "tenant", "/x/blendshapes.npz", 2, "inline", 0))


def test_only_one_instance_wins_a_claim(r):
    register(r, S1)
    a, b = Leases(r, "a"), Leases(r, "b")
    assert a.unowned() == [S1]
    assert a.claim(S1) is True
    assert b.claim(S1) is False
    assert a.unowned() == [] and b.holder(S1) == "a"


def test_lease_expires_unless_renewed(r):
    register(r, S1)
    timing = LeaseTiming(lease_s=0.3)
    a, b = Leases(r, "a", timing=timing), Leases(r, "b", timing=timing)
    assert a.claim(S1)
    for _ in range(4):  # renewing keeps it past several lease lengths
        time.sleep(0.15)
        assert a.renew([S1]) == {S1: True}
    time.sleep(0.45)  # a dies: no renewal
    assert b.unowned() == [S1] and b.claim(S1)
    assert a.renew([S1]) == {S1: False}  # a's late renewal does not steal it back
    assert b.holder(S1) == "b"


def test_release_and_deleted_sessions(r):
    register(r, S1)
    a, b = Leases(r, "a"), Leases(r, "b")
    a.claim(S1)
    b.release(S1)  # not b's: no effect
    assert a.holder(S1) == "a"
    a.release(S1)
    assert a.holder(S1) is None
    a.claim(S1)
    bus.delete_session(r, S1)
    assert a.renew([S1]) == {S1: False} and a.unowned() == []


def test_roles_hold_separate_leases(r):
    register(r, S1)
    tracking, translation = Leases(r, "t1", "tracking"), Leases(r, "x1", "translation")
    assert tracking.claim(S1) and translation.claim(S1)
    assert tracking.holder(S1) == "t1" and translation.holder(S1) == "x1"
