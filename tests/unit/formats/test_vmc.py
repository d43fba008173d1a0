"""VMC out: the encoder against python-osc's decoder, and real OSC UDP servers on 127.0.0.1
receiving `magicmirror live --camera FIXTURE.mp4 --vmc` and `magicmirror track TAKE --vmc`."""

from __future__ import annotations

import collections
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_server import ThreadingOSCUDPServer
from scipy.spatial.transform import Rotation

from magicmirror.errors import InputError
from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.vmc import VmcEncoder, head_quaternion, osc_message, parse_target

REPO = Path(__file__).resolve().parents[3]
FRONTAL = np.diag([1.0, -1.0, -1.0])


def test_a_frame_is_52_blend_values_an_apply_and_the_head_bone():
    weights = np.linspace(0, 1, 52)
    turn = Rotation.from_euler("y", 30, degrees=True)
    messages = list(OscBundle(VmcEncoder().frame(weights, FRONTAL @ turn.as_matrix())))
    assert [m.address for m in messages] == ["/VMC/Ext/Blend/Val"] * 52 + ["/VMC/Ext/Blend/Apply",
                                                                          "/VMC/Ext/Bone/Pos"]
    assert [m.params[0] for m in messages[:52]] == list(APPLE_NAMES)
    np.testing.assert_allclose([m.params[1] for m in messages[:52]], weights, atol=1e-7)  # float32
    bone = messages[-1].params
    assert bone[0] == "Head" and bone[1:4] == [0.0, 0.0, 0.0]
    x, y, z, w = turn.as_quat()  # ours (right-handed) -> Unity's left-handed: x, y negated
    np.testing.assert_allclose(bone[4:], [-x, -y, z, w], atol=1e-6)
    assert len(list(OscBundle(VmcEncoder().frame(weights, None)))) == 53  # no pose: no bone


def test_head_quaternion_matches_scipy_on_random_rotations():
    for seed in range(20):
        m = Rotation.random(random_state=seed)
        x, y, z, w = m.as_quat()
        expected = np.array([-x, -y, z, w]) * np.sign(w)
        np.testing.assert_allclose(head_quaternion(FRONTAL @ m.as_matrix()), expected, atol=1e-9)


def test_osc_strings_are_padded_to_four_bytes():
    assert osc_message("/a") == b"/a\0\0,\0\0\0"
    assert len(osc_message("/VMC/Ext/Blend/Val", "jawOpen", 0.5)) % 4 == 0


@pytest.mark.parametrize(("text", "expected"), [("127.0.0.1:9000", ("127.0.0.1", 9000)),
                                                ("localhost", ("localhost", 39539))])
def test_targets(text, expected):
    assert parse_target(text) == expected


@pytest.mark.parametrize("text", ["host:notaport", "host:0", ":39539", "host:70000"])
def test_bad_targets_say_what_is_expected(text):
    with pytest.raises(InputError, match="HOST:PORT"):
        parse_target(text)


class Receiver:
    """A real OSC UDP server (python-osc) on 127.0.0.1 counting what VMC sends."""

    def __init__(self) -> None:
        self.counts: collections.Counter = collections.Counter()
        self.names: set[str] = set()
        d = Dispatcher()
        d.map("/VMC/Ext/Blend/Val", self._blend)
        d.map("/VMC/Ext/Blend/Apply", lambda *_: self.counts.update(["apply"]))
        d.map("/VMC/Ext/Bone/Pos", lambda _a, name, *_: self.counts.update([f"bone:{name}"]))
        self.server = ThreadingOSCUDPServer(("127.0.0.1", 0), d)
        self.port = self.server.server_address[1]
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def _blend(self, _address, name, value) -> None:
        self.counts["val"] += 1
        self.names.add(name)

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "magicmirror.cli.main", *args], cwd=REPO, timeout=300,
                          capture_output=True, text=True)


@pytest.mark.slow
def test_live_desktop_tracker_sends_vmc_at_the_frame_rate(faces_dir, tmp_path):
    video = faces_dir / "videos/liveportrait/d3.mp4"
    frames = 60
    receiver = Receiver()
    try:
        done = run_cli("live", "--camera", str(video), "--vmc", f"127.0.0.1:{receiver.port}",
                       "--max-frames", str(frames))
        assert done.returncode == 0, done.stderr
    finally:
        receiver.close()
    c = receiver.counts
    assert c["val"] >= 0.9 * frames * 52 and receiver.names == set(APPLE_NAMES)
    assert c["apply"] >= 0.9 * frames and c["bone:Head"] == c["apply"]


@pytest.mark.slow
def test_track_replays_a_take_over_vmc(faces_dir, tmp_path):
    take = tmp_path / "w.json"
    done = run_cli("track", str(faces_dir / "videos/liveportrait/d3.mp4"), "--out", str(take), "--max-frames", "30")
    assert done.returncode == 0, done.stderr
    receiver = Receiver()
    try:
        done = run_cli("track", str(take), "--vmc", f"127.0.0.1:{receiver.port}")
        assert done.returncode == 0, done.stderr
    finally:
        receiver.close()
    assert receiver.counts["val"] >= 0.9 * 30 * 52 and receiver.counts["bone:Head"] >= 27
    assert "30 frames sent" in done.stderr


def test_a_take_without_vmc_or_a_video_without_out_is_a_clear_error(tmp_path):
    take = tmp_path / "w.json"
    take.write_text("{}")
    done = run_cli("track", str(take))
    assert done.returncode == 2 and "--vmc" in done.stderr and "Traceback" not in done.stderr
