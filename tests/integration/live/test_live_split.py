"""The split deployment: tracking -> `tracked` stream -> translation service -> client."""

from __future__ import annotations

import pytest

from magicmirror.proto_gen import live_pb2 as pb
from magicmirror.translation.serving import weights_dir_for
from tests.integration.live.conftest import LiveStack

pytestmark = pytest.mark.slow
HAS_WEIGHTS = (weights_dir_for("builtin") / "meta.json").is_file()


@pytest.fixture
def split(stack_factory) -> LiveStack:
    ls = LiveStack(stack_factory(workers=0, MM_LIVE_TRANSLATION="service"))
    ls.start_tracking()
    proc = ls.stack.start("services.translation")
    proc.wait_log("started")
    return ls


@pytest.mark.skipif(not HAS_WEIGHTS, reason="no trained builtin translator (magicmirror train)")
def test_translation_service_returns_caricatures(split, video_frames):
    report = split.run(split.ws_url(split.avatar()), video_frames[:90], fps=30)
    tracked = [r for r in report.results if not r.lost]
    assert len(tracked) >= 10, (report.errors, split.stack.logs())
    assert all(r.mode == pb.MODE_CARICATURE for r in tracked)
    assert all(r.timings.translate_ms > 0 for r in tracked)


@pytest.mark.skipif(HAS_WEIGHTS, reason="a trained translator exists; covered by the test above")
def test_split_session_without_translator_ends_with_the_reason(split, video_frames):
    report = split.run(split.ws_url(split.avatar()), video_frames[:60], fps=30)
    fatal = [e for e in report.errors if e.fatal]
    assert fatal and fatal[0].code == pb.Error.NO_SERVICE
    assert "translation service cannot serve this session" in fatal[0].message
    assert "no trained translator" in fatal[0].message
