"""``/rig/status``: the RigStatus frames decoded in the session, checked against cantools'
own decoding of the raw frames recorded beside them."""

from __future__ import annotations

import cantools
import numpy as np
import pytest

from pendhil import cli
from pendhil.can.contract import dbc_path
from pendhil.log import open_session

FIELDS = {"State": "state", "EndStopNeg": "end_stop_neg", "EndStopPos": "end_stop_pos",
          "OverPressure": "over_pressure", "CmdTimeout": "cmd_timeout",
          "CmdE2EError": "cmd_e2e_error", "SensorFault": "sensor_fault",
          "ValveApplied": "valve_applied", "CmdErrors": "cmd_errors", "Uptime": "uptime"}


def _session(tmp_path, *extra):
    assert cli.main(["hil", "--lockstep", "--duration", "0.3", "--out", str(tmp_path),
                     *extra]) in (0, 1)
    (path,) = tmp_path.glob("*.mcap")
    return open_session(path)


@pytest.mark.parametrize("fault", [(), ("--fault", "silence:valve@0.1")])
def test_rig_status_is_the_decoded_status_frames(tmp_path, fault):
    s = _session(tmp_path, *fault)
    msg = cantools.database.load_file(str(dbc_path())).get_message_by_name("RigStatus")
    f = s.topic("can")
    sel = (f["can_id"] == msg.frame_id) & f["rx"] & np.isin(f["cls"], [0, 2])
    assert sel.sum() >= 25  # every 10 ms, and at once on a fault
    st = s.topic("/rig/status")
    assert np.array_equal(st["t"], f["t"][sel])
    assert np.array_equal(st["counter"], f["data"][sel][:, 1] & 0x0F)
    for k, row in enumerate(f["data"][sel]):
        want = msg.decode(bytes(row), decode_choices=False, scaling=True)
        for sig, name in FIELDS.items():
            assert st[name][k] == pytest.approx(want[sig], abs=1e-12), (k, sig)
    if fault:  # the rig's own command timeout latches: FAULT with CmdTimeout
        assert st["cmd_timeout"][-1] and st["state"][-1] == 3
        assert not st["cmd_timeout"][0] and st["state"][0] in (0, 2)
    else:
        assert not st["cmd_timeout"].any() and st["state"][-1] == 2


def test_a_co_simulation_session_has_no_rig_status(tmp_path):
    from pendhil.log import Recorder

    with Recorder.create(tmp_path, scenario="sim", writer="thread") as rec:
        rec.can(0.0, 0x120, bytes(8), True, 0)  # no "hil" record: nothing is derived
    (path,) = tmp_path.glob("*.mcap")
    assert not open_session(path).has("/rig/status")
