"""``pendhil rig`` takes the bus options ``pendhil hil`` takes (drivers/README.md promises
them for every command): ``--interface/--channel/--bitrate`` over the profile,
``--profile python-can``, ``--key-file``, ``--bus-kwargs`` and a live ``--can-log``."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import socket
import subprocess
import sys
import time
import uuid

import can
import pytest

from pendhil.cli import main
from pendhil.commands import hil as hil_command
from pendhil.commands import rig as rig_command
from pendhil.log import open_session
from pendhil.log.export.canfiles import can_messages

BUS_OPTIONS = {"--profile", "--interface", "--channel", "--bitrate", "--key-file",
               "--bus-kwargs", "--can-log"}


def _rig(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["rig", *argv])
    return rc, out.getvalue(), err.getvalue()


def _options(module: object) -> set[str]:
    parser = argparse.ArgumentParser()
    module.add_arguments(parser)  # type: ignore[attr-defined]
    return {s for a in parser._actions for s in a.option_strings}


def test_rig_and_hil_take_the_same_bus_options() -> None:
    assert BUS_OPTIONS <= _options(rig_command)
    assert BUS_OPTIONS <= _options(hil_command)


def test_the_interface_option_reaches_the_rigs_profile() -> None:
    # the default profile (remote) is a bus between processes; --interface virtual makes
    # it python-can's in-process bus, which a rig in its own process must refuse
    rc, _, err = _rig(["--interface", "virtual", "--no-log"])
    assert rc == 2 and "in-process virtual bus" in err


def test_python_cans_own_configuration_is_a_rig_profile(monkeypatch) -> None:
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", "pendhil-rig-test")
    rc, _, err = _rig(["--profile", "python-can", "--no-log"])
    assert rc == 2 and "profile 'python-can'" in err and "in-process virtual bus" in err


@pytest.mark.parametrize("argv, fragment", [
    (["--bitrate", "0"], "bitrate"),
    (["--bus-kwargs", "host"], "--bus-kwargs"),
    (["--can-log", "bus.log"], "--can-log"),
])
def test_bad_bus_options_are_named_errors(argv, fragment, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    rc, _, err = _rig([*argv, "--no-log"])
    assert rc == 2 and fragment in err and err.startswith("pendhil: error:")
    assert not (tmp_path / "bus.log").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_the_rigs_can_log_holds_every_frame_of_its_session(tmp_path) -> None:
    pytest.importorskip("can_remote", reason="python-can-remote is not installed")
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "can_remote", "--interface", "virtual",
                               "--channel", f"rigcli-{uuid.uuid4().hex[:8]}",
                               "--host", "127.0.0.1", "--port", str(port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while True:
            assert server.poll() is None
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "the server never listened"
                time.sleep(0.1)
        log = tmp_path / "rig.log"
        # the shipped remote profile on this server's port (--channel over the profile)
        rc, out, err = _rig(["--channel", f"ws://127.0.0.1:{port}/", "--duration", "0.3",
                             "--out", str(tmp_path), "--can-log", str(log), "--json"])
    finally:
        server.terminate()
        server.wait(timeout=30)
    assert rc == 0, err
    doc = json.loads(out)
    recorded = list(can_messages(open_session(doc["log"])))
    live = list(can.LogReader(str(log)))
    # no controller: the rig sends its power-up sample and status until it ends
    assert recorded and len(live) == len(recorded)
    assert {m.arbitration_id for m in live} >= {0x110, 0x111, 0x120}
    for a, b in zip(live, recorded, strict=True):
        assert (a.arbitration_id, bytes(a.data), a.is_rx) == \
            (b.arbitration_id, bytes(b.data), b.is_rx)
