"""``pendhil hil`` on the command line: the bus options over the profile, a live CAN log."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import can
import pytest

from pendhil.cli import main
from pendhil.log import open_session
from pendhil.log.export.canfiles import can_messages


def _hil(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["hil", *argv])
    return rc, out.getvalue(), err.getvalue()


def test_can_log_beside_the_session_holds_every_recorded_frame(tmp_path: Path) -> None:
    log = tmp_path / "bus.log"
    rc, out, err = _hil(["--lockstep", "--duration", "0.3", "--out", str(tmp_path),
                         "--can-log", str(log), "--json"])
    assert rc == 0, err
    doc = json.loads(out)
    session = open_session(doc["log"])
    recorded = list(can_messages(session))
    live = list(can.LogReader(str(log)))
    assert len(recorded) > 500 and len(live) == len(recorded)
    for a, b in zip(live, recorded, strict=True):
        assert (a.arbitration_id, bytes(a.data), a.is_rx) == \
            (b.arbitration_id, bytes(b.data), b.is_rx)


def test_can_log_needs_the_session(tmp_path: Path) -> None:
    rc, _, err = _hil(["--lockstep", "--duration", "0.1", "--no-log",
                       "--can-log", str(tmp_path / "bus.log")])
    assert rc == 2 and "--can-log" in err
    assert not (tmp_path / "bus.log").exists()


def test_interface_and_channel_override_the_profile() -> None:
    # the virtual profile with another channel: a bus of its own, the run as usual
    rc, out, err = _hil(["--lockstep", "--duration", "0.2", "--no-log", "--json",
                         "--channel", "pendhil-test-channel"])
    assert rc == 0, err
    assert json.loads(out)["interface"] == "virtual"
    rc, _, err = _hil(["--lockstep", "--duration", "0.1", "--no-log",
                       "--interface", "no-such-interface"])
    assert rc == 2 and "no-such-interface" in err


@pytest.mark.parametrize("bad", ["0", "-5"])
def test_a_bad_bitrate_is_named(bad: str) -> None:
    rc, _, err = _hil(["--lockstep", "--duration", "0.1", "--no-log", "--bitrate", bad])
    assert rc == 2 and "bitrate" in err.lower()
