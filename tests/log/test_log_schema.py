"""The session layout's version: today's names, files of the old layout, event fields."""

from __future__ import annotations

import inspect
import io
import json
import struct

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from pendhil import cli
from pendhil.log import Recorder, open_session
from pendhil.log.record.events import for_people
from pendhil.log.topics import SCHEMA_VERSION

EST = ("x", "x_dot", "theta", "theta_dot", "force", "force_dot")
#: the /estimate schema of layout version 1, as those files carry it
OLD_ESTIMATE = ("# pendhil_msgs/msg/StateEstimate: state estimate in the order of eq. (22): "
                "x, x_dot, theta, theta_dot, F, F_dot\nfloat64 t  # s\nfloat64 x1\n"
                "float64 x2\nfloat64 x3\nfloat64 x4\nfloat64 x5\nfloat64 x6\n")


def _old_layout_file(path, est, t, start_ns=1_700_000_000_000_000_000):
    """A version-1 session written with mcap's own writer: no schema_version key, the
    estimate's fields called x1 … x6."""
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="pendhil 0.1.0")
        w.add_metadata("session", {"scenario": "old", "start_ns": str(start_ns),
                                   "clock": "virtual"})
        sid = w.register_schema("pendhil_msgs/msg/StateEstimate", "ros2msg",
                                OLD_ESTIMATE.encode())
        cid = w.register_channel("/estimate", "cdr", sid)
        for k, tk in enumerate(t):
            lt = start_ns + round(tk * 1e9)
            w.add_message(cid, lt, b"\x00\x01\x00\x00" + struct.pack("<7d", tk, *est[k]),
                          lt)
        w.finish()


def test_an_old_layout_file_reads_under_todays_names(tmp_path, capsys):
    rng = np.random.default_rng(3)
    t = np.arange(400) * 1e-3
    est = rng.normal(size=(400, 6)) * 1e-3
    path = tmp_path / "old.mcap"
    _old_layout_file(path, est, t)
    s = open_session(path)
    assert s.schema_version == 1
    e = s.topic("estimate")
    assert e.fields == ("t", *EST)
    assert np.array_equal(np.column_stack([e[f] for f in EST]), est)
    assert np.array_equal(e["t"], t)
    assert cli.main(["analyze", str(path), "--json"]) == 0  # measured from the estimate
    assert json.loads(capsys.readouterr().out)


def test_new_sessions_carry_the_version_and_the_names(tmp_path):
    with Recorder.create(tmp_path, scenario="v2", writer="thread") as rec:
        rec.estimate(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    (path,) = tmp_path.glob("*.mcap")
    s = open_session(path)
    assert s.schema_version == SCHEMA_VERSION == 2
    assert s.meta("session", "schema_version") == 2
    e = s.topic("estimate")
    assert [float(e[f][0]) for f in EST] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    # code written for the old names still reads them (x1 … x6 = today's fields)
    assert [float(e[f"x{k}"][0]) for k in range(1, 7)] == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def test_events_name_their_source_line_and_round_numbers_for_people(tmp_path):
    with Recorder.create(tmp_path, scenario="ev", writer="thread") as rec:
        line = inspect.currentframe().f_lineno + 1
        rec.event(1.503, "warning", "hil.safe", f"safe state since {0.1 + 1.403} s: stale")
        rec.event(2.0, "info", "given", "x", file="somewhere.c", line=12)
    (f,) = tmp_path.glob("*.mcap")
    evs = open_session(f).events()
    assert evs[0]["message"] == "safe state since 1.503 s: stale"
    assert 0.1 + 1.403 == 1.5030000000000001  # the float noise the rounding removes
    assert evs[0]["name"] == "hil.safe"
    assert evs[0]["file"].endswith("tests/log/test_log_schema.py") and evs[0]["line"] == line
    assert (evs[1]["file"], evs[1]["line"]) == ("somewhere.c", 12)
    with f.open("rb") as fh:  # the stored foxglove.Log message itself
        msgs = [json.loads(m.data) for _s, c, m in make_reader(fh).iter_messages()
                if c.topic == "/events"]
    assert msgs[0]["line"] == line and msgs[0]["name"] == "hil.safe"


def test_for_people_keeps_what_people_wrote():
    assert for_people("t = 0.30000000000000004 s") == "t = 0.3 s"
    assert for_people("age 1.23456789e-05 s") == "age 1.23457e-05 s"
    assert for_people("12.5 ms, 0x120, 3 frames, v1.2.3, 1.0000001") == \
        "12.5 ms, 0x120, 3 frames, v1.2.3, 1"
    assert for_people("-2.000000001 V") == "-2 V"


def test_old_layout_is_readable_by_mcap_too(tmp_path):
    """The fixture is a valid MCAP (not something only our scanner accepts)."""
    path = tmp_path / "old.mcap"
    _old_layout_file(path, np.zeros((3, 6)), np.arange(3) * 1e-3)
    with path.open("rb") as fh:
        assert len(list(make_reader(fh).iter_messages())) == 3
    assert io.BytesIO(path.read_bytes()).read(8) == b"\x89MCAP0\r\n"
