"""The ``remote`` bus profile (python-can-remote): a CAN bus between processes over a
loopback websocket, for hosts without SocketCAN (this one). Its own server runs on
127.0.0.1 at a free port; two processes exchange frames through it, and the lock-step loop
runs over it with the VirtualRig on its own websocket.

The answers are independent of the code under test: the child process answers each
frame with ID + 1 and the payload reversed, which the test computes itself; the lock-step
frame counts follow from the DBC's cycle times (2 sensor frames a cycle, RigStatus every
10th)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import can
import pytest

from helpers.cli import run_cli
from helpers.ports import free_port
from pendhil.can.profiles import ProfileError, load_profile
from pendhil.can.secoc import published_key_file

#: the child: opens the profile's bus, says "ready", answers every frame with ID + 1 and
#: the payload reversed until frame 0x7FF, then exits 0
ECHO = """
import sys
import can
from pendhil.can.profiles import load_profile
bus = load_profile(sys.argv[1]).open()
print("ready", flush=True)
while True:
    msg = bus.recv(30)
    if msg is None:
        sys.exit("no frame for 30 s")
    if msg.arbitration_id == 0x7FF:
        break
    bus.send(can.Message(arbitration_id=msg.arbitration_id + 1,
                         data=bytes(reversed(msg.data)), is_extended_id=False))
bus.shutdown()
"""


@pytest.fixture
def remote_profile(remote_server, tmp_path) -> Path:
    """A profile file for a python-can-remote server started here on 127.0.0.1 (a free
    port, a python-can virtual bus private to this test); the server is ended after."""
    return remote_server.profile(tmp_path / "remote-test.toml", name="remote-test",
                                 rig="virtual", key_file=published_key_file())


def test_two_processes_exchange_frames_in_order_through_the_server(remote_profile):
    child = subprocess.Popen([sys.executable, "-c", ECHO, str(remote_profile)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    bus = load_profile(remote_profile).open()
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "ready", child.stderr
        sent = [(0x100 + 2 * (k % 8), bytes((k + j) & 0xFF for j in range(1 + k % 8)))
                for k in range(200)]
        got = []
        for can_id, data in sent:
            bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
            msg = bus.recv(30)
            assert msg is not None, "no answer within 30 s"
            got.append((msg.arbitration_id, bytes(msg.data)))
        assert got == [(i + 1, bytes(reversed(d))) for i, d in sent]
        bus.send(can.Message(arbitration_id=0x7FF, data=b"", is_extended_id=False))
        assert child.wait(timeout=60) == 0, child.stderr.read() if child.stderr else ""
    finally:
        bus.shutdown()
        if child.poll() is None:
            child.kill()
            child.wait()


def test_lockstep_loop_over_the_remote_bus(remote_profile):
    # the loop and the VirtualRig are two websocket clients: every frame crosses the
    # server's process; lock-step waits for the other side's frames
    proc = run_cli("hil", "--profile", str(remote_profile), "--lockstep", "--duration", "0.5",
                   "--no-log", "--json", timeout=600)
    assert proc.returncode == 0, proc.stderr
    run = json.loads(proc.stdout)
    assert run["balanced"] and run["safety_events"] == [], run
    n = round(0.5 / run["ts"])
    assert run["cycles"] == n
    # lock-step over an asynchronous bus waits up to 5 ms for the other side's frames
    # (pendhil.hil.runner): a host stall longer than that on this shared machine makes a
    # frame one cycle late, so the counts are bounded, not exact
    expected = 2 * n + n // 10  # Encoder + Pressure every cycle, RigStatus every 10th
    assert 0.95 * expected <= run["frames"]["ok"] <= expected, run["frames"]
    assert 0.95 * n <= run["rig"]["cmd_frames"]["ok"] <= n, run["rig"]["cmd_frames"]


def test_remote_profile_without_a_server_says_how_to_start_it(tmp_path):
    pytest.importorskip("can_remote", reason="python-can-remote is not installed")
    port = free_port()  # nothing listens there
    p = tmp_path / "remote-none.toml"
    p.write_text(f'interface = "remote"\nchannel = "ws://127.0.0.1:{port}/"\n'
                 f'bitrate = 1000000\n')
    with pytest.raises(ProfileError) as err:
        load_profile(p).open()
    msg = str(err.value)
    assert f"cannot open bus remote:ws://127.0.0.1:{port}/" in msg, msg
    assert "python -m can_remote" in msg and f"--port {port}" in msg, msg
    assert "--host 127.0.0.1" in msg, msg


def test_the_shipped_remote_profile_is_loopback():
    prof = load_profile("remote")
    assert prof.interface == "remote"
    assert prof.channel.startswith("ws://127.0.0.1:"), prof.channel
