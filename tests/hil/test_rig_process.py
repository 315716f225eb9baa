"""The rig as its own process: ``pendhil rig`` and ``pendhil hil --rig external`` as two
real processes on a bus between them — the ``remote`` profile (python-can-remote, its
server started here on 127.0.0.1) on this host, SocketCAN vcan0 in the vcan tier.

* lock-step across processes is deterministic: the rig's recorded plant state equals the
  in-process lock-step run's exactly, and the direct co-simulation within the lock-step
  tolerance of tests/hil/test_hil.py, whatever the bus latency;
* kill the rig → the controller goes safe (stale sensors / heartbeat), recorded;
* kill the controller → the rig's own command timeout: FAULT (CmdTimeout), valve neutral,
  in its stdout and its session; a final RigStatus on SIGTERM.

Correctness only: no timing is asserted (the VM of the vcan tier is emulated).
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from helpers.cli import cli_cmd, cli_env
from helpers.remote_bus import RemoteServer
from pendhil.can.contract import STATE_FAULT, load_contract
from pendhil.can.profiles import socketcan_unavailable
from pendhil.can.secoc import published_key_file
from pendhil.log import open_session

C = load_contract()
#: lock-step waits generous enough for an emulated host (s): a wait that expires means
#: the other side is silent, which must never happen by accident in a live run
WAIT = "5"


@pytest.fixture(scope="module")
def scenario(hil_scenario_file) -> Path:
    """The HIL test scenario of tests/hil/test_hil.py (tests/helpers/scenarios.py), 1 s:
    no stick-slip, so runs that differ only by the wire's quantisation stay close to the
    co-simulation."""
    return hil_scenario_file("rigproc-test", duration=1.0)


def _remote(server: RemoteServer, tmp_path: Path) -> Path:
    """A profile of ``server``, the rig external."""
    return server.profile(tmp_path / "remote-external.toml", name="remote-external",
                          rig="external", key_file=published_key_file())


@pytest.fixture(params=[pytest.param("remote", id="remote"),
                        pytest.param("vcan0", id="socketcan-vcan0", marks=pytest.mark.vcan)])
def bus(request, tmp_path) -> Iterator[Path]:
    """A profile file of a bus between processes, the rig external."""
    if request.param == "vcan0":
        reason = socketcan_unavailable()
        if reason:
            pytest.skip(f"socketcan on vcan0 unavailable: {reason}")
        p = tmp_path / "vcan0-external.toml"
        p.write_text('name = "vcan0-external"\ninterface = "socketcan"\nchannel = "vcan0"\n'
                     f'bitrate = 1000000\nrig = "external"\nkey_file = "{published_key_file()}"\n'
                     '[options]\nreceive_own_messages = false\n')
        yield p
    else:
        yield _remote(request.getfixturevalue("remote_server"), tmp_path)


class Proc:
    """A child ``python -m pendhil …`` with its stdout read line by line."""

    def __init__(self, argv: list[str], out: Path) -> None:
        self.out = out
        self.f = out.open("w")
        self.p = subprocess.Popen(cli_cmd(*argv), stdout=self.f,
                                  stderr=subprocess.STDOUT, text=True,
                                  env=cli_env(PYTHONUNBUFFERED="1"))

    def text(self) -> str:
        return self.out.read_text()

    def wait_for(self, *fragments: str, timeout: float = 300) -> None:
        """Until one of ``fragments`` is in the output."""
        deadline = time.monotonic() + timeout
        fragment = " or ".join(map(repr, fragments))
        while not any(f in self.text() for f in fragments):
            assert self.p.poll() is None, f"exited {self.p.returncode}:\n{self.text()}"
            assert time.monotonic() < deadline, f"no {fragment} in:\n{self.text()}"
            time.sleep(0.05)

    def end(self, sig: int = signal.SIGTERM, timeout: float = 120) -> int:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        try:
            return self.p.wait(timeout=timeout)
        finally:
            self.f.close()

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()
        self.f.close()


def _rig(bus: Path, scenario: Path, tmp_path: Path, *extra: str) -> Proc:
    rig = Proc(["rig", "--profile", str(bus), "--scenario", str(scenario), "--out",
                str(tmp_path / "rig-logs"), "--lockstep-wait", WAIT, *extra],
               tmp_path / "rig.out")
    rig.wait_for("rig: ready")
    return rig


def _hil(bus: Path, scenario: Path, tmp_path: Path, *extra: str) -> list[str]:
    return cli_cmd("hil", "--profile", str(bus), "--rig", "external", "--scenario",
                   str(scenario), "--json", "--out", str(tmp_path / "hil-logs"),
                   "--lockstep-wait", WAIT, *extra)


def _rig_session(text: str) -> Path:
    line = [ln for ln in text.splitlines() if "session: " in ln][-1]
    return Path(line.split("session: ")[-1].strip())


def _plant(path: Path) -> np.ndarray:
    d = open_session(path).topic("/plant/state").data
    return np.column_stack([d[n] for n in ("t", "x", "x_dot", "theta", "theta_dot",
                                           "force", "force_dot")])


def test_lockstep_across_processes_equals_the_in_process_run(bus, scenario, tmp_path):
    from pendhil.cosim.session import simulate
    from pendhil.hil.session import SessionConfig, run_session
    from pendhil.scenario import build_run, load_scenario

    rig = _rig(bus, scenario, tmp_path, "--lockstep")
    try:
        proc = subprocess.run(_hil(bus, scenario, tmp_path, "--lockstep", "--duration",
                                   "0.5"), capture_output=True, text=True, timeout=1200)
        assert proc.returncode == 0, proc.stderr
        # the controller's last act was SAFE: the rig is left SAFE, no CmdTimeout later
        rig.wait_for("SAFE, valve neutral")
        time.sleep(0.2)
        assert rig.end() == 130, rig.text()
    finally:
        rig.kill()
    d = json.loads(proc.stdout)
    assert d["balanced"] and d["safety_events"] == [], d
    assert d["rig_mode"] == "external" and d["metrics_source"] == "estimate"
    # every cycle got the rig's frames of its own cycle within the wait (none ran out:
    # a controller that started after the rig's first power-up sample still found its
    # RigStatus in a repeated one)
    assert d["lockstep_waits_expired"] == 0
    n = d["cycles"]
    assert n == 500
    # the rig's own record of its plant, rig time 0 … n·ts (it runs on after the
    # controller stopped: only the controlled part is compared)
    R = _plant(_rig_session(rig.text()))[: n]
    # the same run with the rig in the controller's process: identical, bit for bit
    ref, _ = run_session(SessionConfig(scenario=scenario, lockstep=True, record=False,
                                       duration=0.5))
    np.testing.assert_array_equal(R[:, 0], ref.history["t"])
    np.testing.assert_array_equal(R[:, 1:], ref.history["X"])
    # and the direct co-simulation within the lock-step tolerance of tests/hil/test_hil.py
    sc = load_scenario(scenario)
    direct = simulate(build_run(sc, sc.runs[0]), stop_on_fall=False)
    k = min(len(direct.t), n)
    assert np.abs(R[:k, 3] - direct.X[:k, 2]).max() < 5e-4
    assert np.abs(R[:k, 1] - direct.X[:k, 0]).max() < 5e-3
    text = rig.text()
    assert "ACTIVE" in text and "ended (SIGTERM): SAFE" in text and "CmdTimeout" not in text


def test_killing_the_rig_sends_the_controller_to_its_safe_state(bus, scenario, tmp_path):
    rig = _rig(bus, scenario, tmp_path, "--lockstep")
    hil = subprocess.Popen(_hil(bus, scenario, tmp_path, "--lockstep", "--duration", "3"),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        rig.wait_for("ACTIVE")
        time.sleep(0.3)
        rig.kill()  # SIGKILL: the rig says nothing more
        out, err = hil.communicate(timeout=1200)
    finally:
        rig.kill()
        if hil.poll() is None:
            hil.kill()
            hil.wait()
    assert hil.returncode == 1, err  # not balanced: it went safe
    d = json.loads(out)
    ev = d["safety_events"][0]
    assert ev["reason"] in ("stale", "status-timeout"), ev
    assert d["safe_state_reached_s"] is not None
    events = {e["name"] for e in open_session(d["log"]).events()}
    assert f"safety.{ev['reason']}" in events and "hil.safe" in events


def test_killing_the_controller_sends_the_rig_to_fault_valve_neutral(bus, scenario,
                                                                      tmp_path):
    rig = _rig(bus, scenario, tmp_path, "--lockstep")
    hil = subprocess.Popen(_hil(bus, scenario, tmp_path, "--lockstep", "--duration", "60",
                                "--no-log"),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        rig.wait_for("ACTIVE")
        time.sleep(0.3)
        hil.kill()
        hil.wait()
        rig.wait_for("FAULT (CmdTimeout), valve neutral")
        assert rig.end() == 130  # SIGTERM, like every other command
    finally:
        hil.kill()
        rig.kill()
    text = rig.text()
    assert text.count("the controller is silent") == 1  # once, with its last command's time
    assert "no command since rig t = " in text
    assert "ended (SIGTERM): FAULT, valve neutral" in text
    s = open_session(_rig_session(text))
    assert any("FAULT (CmdTimeout)" in e["message"] for e in s.events())
    # the last frame the rig sent is its final RigStatus: FAULT, CmdTimeout, valve 5 V
    frames = s.topic("/can/frames").data
    tx = frames[~frames["rx"].astype(bool)]
    last = tx[-1]
    assert int(last["can_id"]) == C.status.frame_id
    v = C.status.decode(bytes(last["data"][: int(last["dlc"])]))
    i = C.status.index
    assert v[i["State"]] == STATE_FAULT and v[i["CmdTimeout"]] == 1
    assert v[i["ValveApplied"]] == pytest.approx(5.0)


# ---- real time, this host only (the vcan tier's VM is emulated: lock-step only there) -----
@pytest.fixture
def remote_bus(remote_server, tmp_path) -> Path:
    return _remote(remote_server, tmp_path)


def test_realtime_controller_killed_rig_times_out_by_itself(remote_bus, scenario,
                                                            tmp_path):
    # both sides on their own wall clocks; a controller that dies while the rig obeys its
    # ENABLE commands leaves it to its own 20-cycle timeout (CmdTimeout); one that had gone
    # safe (a loaded host: then it sent SAFE frames) leaves it SAFE — no fault to latch
    rig = _rig(remote_bus, scenario, tmp_path)
    hil = subprocess.Popen(_hil(remote_bus, scenario, tmp_path, "--duration", "60",
                                "--no-log"),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        # the first command received: ACTIVE, or SAFE when the controller went safe at
        # once (real time over this bus rarely holds on a loaded host: drivers/README.md)
        rig.wait_for("s: ACTIVE", "s: SAFE")
        time.sleep(0.5)
        hil.kill()
        hil.wait()
        states = [ln for ln in rig.text().splitlines() if ": ACTIVE" in ln or ": SAFE" in ln]
        if ": ACTIVE" in states[-1]:
            rig.wait_for("FAULT (CmdTimeout), valve neutral")
            final = "FAULT"
        else:
            time.sleep(0.5)
            final = "SAFE"
        assert rig.end() == 130
    finally:
        hil.kill()
        rig.kill()
    assert f"ended (SIGTERM): {final}, valve neutral" in rig.text()


def test_realtime_rig_killed_controller_goes_safe(remote_bus, scenario, tmp_path):
    # issue 21: after the rig was SIGKILLed, `hil --duration 60` ran on for 56.7 s; now
    # the run ends once the rig's heartbeat is older than the status timeout
    rig = _rig(remote_bus, scenario, tmp_path)
    hil = subprocess.Popen(_hil(remote_bus, scenario, tmp_path, "--duration", "60"),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        rig.wait_for("s: ACTIVE", "s: SAFE")
        time.sleep(0.3)
        rig.kill()
        t_kill = time.monotonic()
        out, err = hil.communicate(timeout=300)
        after_kill = time.monotonic() - t_kill
    finally:
        rig.kill()
        if hil.poll() is None:
            hil.kill()
            hil.wait()
    d = json.loads(out)
    assert not d["balanced"] and d["safe_state_reached_s"] is not None, err
    assert d["ended"]["reason"] == "rig-silent", d.get("ended")
    assert "the rig went silent" in d["ended"]["message"]
    # the process ends within seconds (its session closed and written), not 60 s
    assert after_kill < 15, after_kill
    assert d["ended"]["t"] < 20
    # stale sensors or a silent heartbeat — or, on a loaded host, an earlier stall trip:
    # the controller is safe either way, and the trip is recorded
    ev = d["safety_events"][0]
    events = {e["name"] for e in open_session(d["log"]).events()}
    assert f"safety.{ev['reason']}" in events


@pytest.mark.parametrize("argv", [["rig", "--profile", "virtual", "--no-log"],
                                  ["hil", "--profile", "virtual", "--rig", "external",
                                   "--lockstep", "--no-log"]])
def test_the_in_process_bus_is_refused_for_a_rig_in_another_process(argv, capsys):
    from pendhil.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "in-process virtual bus" in err and "vcan0" in err and "remote" in err


# ---- the rig's lifecycle between sessions (real time, remote) ------------------------------
def _controller(bus: Path):
    """A CanRig of this test process on the profile's bus (a controller that sends a few
    commands and then disappears)."""
    from pendhil.can.controller_node import ControllerNode
    from pendhil.can.profiles import load_profile

    profile = load_profile(bus)
    b = profile.open()
    return b, ControllerNode(b, key=profile.key())


def _hil_run(bus: Path, scenario: Path, tmp_path: Path, *extra: str
             ) -> subprocess.CompletedProcess[str]:
    return subprocess.run(_hil(bus, scenario, tmp_path, "--duration", "0.3", *extra),
                          capture_output=True, text=True, timeout=300)


def _events(d: dict) -> list[dict]:
    return open_session(d["log"]).events()


def test_a_faulted_rig_gets_the_reset_handshake_or_a_named_error(remote_bus, scenario,
                                                                 tmp_path):
    from pendhil.can.e2e import protect

    rig = _rig(remote_bus, scenario, tmp_path)
    try:
        # a controller that enables the rig and dies: CmdTimeout (FAULT)
        b, ctl = _controller(remote_bus)
        try:
            for _ in range(5):
                ctl.write(0.0)
                time.sleep(0.001)
        finally:
            b.shutdown()
        rig.wait_for("FAULT (CmdTimeout), valve neutral")
        # the next session resets a lone CmdTimeout by default and runs
        first = _hil_run(remote_bus, scenario, tmp_path)
        assert first.returncode in (0, 1), first.stderr
        d = json.loads(first.stdout)
        assert not any(ev["reason"] == "rig-fault" and ev["t"] < 0.01
                       for ev in d["safety_events"]), d["safety_events"]
        notes = [e["message"] for e in _events(d) if e["name"] == "rig.lifecycle"]
        assert notes and "reset handshake" in notes[0] and "CmdTimeout" in notes[0]
        rig.wait_for("s: SAFE, valve neutral")
        # that session ended with SAFE: the next one finds the rig SAFE, not FAULT
        second = _hil_run(remote_bus, scenario, tmp_path)
        assert second.returncode in (0, 1), second.stderr
        d2 = json.loads(second.stdout)
        notes = [e["message"] for e in _events(d2) if e["name"] == "rig.lifecycle"]
        assert notes and "the rig is SAFE" in notes[0], notes
        # forged frames (no key) latch CmdAuthError: not reset without --reset-rig (three
        # counters in step: the rig's E2E check takes the second or third, the MAC fails)
        import can

        b, _ = _controller(remote_bus)
        try:
            for k in range(3):
                data = protect(C.valve.pack_values(k, 1, 0, 9.0, 0), k, C.valve.data_ids)
                b.send(can.Message(arbitration_id=C.valve.frame_id, data=data,
                                   is_extended_id=False))
                time.sleep(0.002)
        finally:
            b.shutdown()
        rig.wait_for("CmdAuthError", timeout=30)
        assert "evidence: " in rig.text()
        refused = _hil_run(remote_bus, scenario, tmp_path)
        assert refused.returncode == 2, refused.stderr
        assert "pendhil: error: the rig is in FAULT (CmdAuthError)" in refused.stderr
        assert "--reset-rig" in refused.stderr and "Traceback" not in refused.stderr
        reset = _hil_run(remote_bus, scenario, tmp_path, "--reset-rig")
        assert reset.returncode in (0, 1), reset.stderr
        d3 = json.loads(reset.stdout)
        notes = [e["message"] for e in _events(d3) if e["name"] == "rig.lifecycle"]
        assert notes and "CmdAuthError" in notes[0] and "reset handshake" in notes[0]
    finally:
        assert rig.end() == 130
