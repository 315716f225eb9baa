"""`pendhil log export`: the bus through python-can's writers, topics as tables.

The oracle is the other side's own reader: ``can.LogReader`` (python-can) for the CAN
formats, pyarrow / the csv module for the tables, compared with what ``open_session``
reads from the MCAP of a real ``hil --lockstep`` session.
"""

from __future__ import annotations

import csv
import json

import can
import numpy as np
import pytest

from pendhil import cli
from pendhil.log import open_session


@pytest.fixture(scope="module")
def hil_session(tmp_path_factory):
    d = tmp_path_factory.mktemp("hil")
    assert cli.main(["hil", "--lockstep", "--duration", "0.15", "--out", str(d)]) == 0
    (path,) = d.glob("*.mcap")
    return path


def _frames(path):
    f = open_session(path).topic("can")
    n = f["dlc"].astype(int)
    data = [bytes(row[:k]) for row, k in zip(f["data"], n, strict=True)]
    return f.log_time / 1e9, f["can_id"].astype(int), data, f["rx"].astype(bool)


CAN_CASES = [("candump", ".log"), ("asc", ".asc"), ("blf", ".blf"), ("csv", ".csv"),
             ("trc", ".trc"), ("mf4", ".mf4")]


def _needs(fmt):
    if fmt == "mf4":
        pytest.importorskip("asammdf")  # python-can's MF4 reader and writer need it


@pytest.mark.parametrize("fmt, suffix", CAN_CASES)
def test_can_export_reads_back_with_python_can(hil_session, tmp_path, capsys, fmt, suffix):
    _needs(fmt)
    out = tmp_path / f"bus{suffix}"
    assert cli.main(["log", "export", str(hil_session), "--format", fmt, "--out", str(out),
                     "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ts, ids, data, rx = _frames(hil_session)
    assert doc["written"] == [{"topic": "/can/frames", "path": str(out), "rows": len(ts)}]
    got = list(can.LogReader(str(out)))
    assert len(got) == len(ts) > 300  # 0.15 s at 1 kHz: ~4 frames a cycle, both ways
    assert [m.arbitration_id for m in got] == list(ids)
    assert [bytes(m.data) for m in got] == data
    assert [m.dlc for m in got] == [len(d) for d in data]
    gt = np.array([m.timestamp for m in got])
    if fmt in ("asc", "trc"):  # time since the first frame (the start in a header)
        assert np.allclose(gt - gt[0], ts - ts[0], rtol=0, atol=1e-6)
    else:  # Unix seconds: candump µs text, BLF ns, CSV the full float, MF4 its start + s
        assert np.allclose(gt, ts, rtol=0, atol=1e-6 if fmt in ("candump", "mf4") else 1e-7)
    if fmt not in ("csv",):  # python-can's CSV has no direction or channel column
        assert [m.is_rx for m in got] == list(rx)
        assert rx.any() and not rx.all()
    if fmt in ("candump", "asc", "blf"):
        want_channel = "can0" if fmt == "candump" else 0
        assert {m.channel for m in got} == {want_channel}


def test_asc_date_is_the_session_start(hil_session, tmp_path):
    """The ASC ``date`` header (and the trigger block) say when the session started, not
    when it was exported."""
    from datetime import datetime

    s = open_session(hil_session)
    out = tmp_path / "bus.asc"
    assert cli.main(["log", "export", str(hil_session), "--format", "asc", "--out",
                     str(out)]) == 0
    first = out.read_text().splitlines()[0]
    assert first.startswith("date ")
    when = datetime.strptime(first[5:], "%a %b %d %H:%M:%S.%f %Y")
    assert abs(when.timestamp() - s.start_ns / 1e9) < 1e-3


@pytest.mark.parametrize("fmt, suffix", CAN_CASES)
def test_live_can_log_reads_back_frame_for_frame(tmp_path, fmt, suffix):
    """``hil --can-log PATH``: the live log of each accepted suffix holds the session's
    frames, read back by python-can's reader for it."""
    _needs(fmt)
    log = tmp_path / f"live{suffix}"
    assert cli.main(["hil", "--lockstep", "--duration", "0.05", "--out", str(tmp_path),
                     "--can-log", str(log)]) == 0
    (session,) = tmp_path.glob("*.mcap")
    ts, ids, data, rx = _frames(session)
    got = list(can.LogReader(str(log)))
    assert [m.arbitration_id for m in got] == list(ids)
    assert [bytes(m.data) for m in got] == data
    if fmt != "csv":
        assert [m.is_rx for m in got] == list(rx)
    if fmt == "asc":
        from datetime import datetime

        first = log.read_text().splitlines()[0]
        when = datetime.strptime(first[5:], "%a %b %d %H:%M:%S.%f %Y")
        assert abs(when.timestamp() - open_session(session).start_ns / 1e9) < 1e-3


@pytest.mark.parametrize("suffix", [".db", ".txt", ".log.gz", ".bin"])
def test_a_can_log_suffix_that_does_not_round_trip_is_refused(tmp_path, capsys, suffix):
    """python-can writes .db (it dropped frames: 1503 of 1550) and .txt (no reader); they
    are refused by name before the session starts, with the formats accepted."""
    log = tmp_path / f"live{suffix}"
    assert cli.main(["hil", "--lockstep", "--duration", "0.05", "--out", str(tmp_path / "s"),
                     "--can-log", str(log)]) == 2
    err = capsys.readouterr().err
    assert str(log) in err and ".asc" in err and ".trc" in err
    assert not log.exists() and not list((tmp_path / "s").glob("*.mcap*"))


def test_candump_export_is_what_candump_writes(hil_session, tmp_path):
    """SocketCAN's ``candump -l`` line: "(sec.usec) can0 ID#DATA" — python-can adds R/T."""
    out = tmp_path / "bus.log"
    assert cli.main(["log", "export", str(hil_session), "--format", "candump", "--out",
                     str(out)]) == 0
    first = out.read_text().splitlines()[0].split()
    assert first[0].startswith("(") and first[0].endswith(")") and first[1] == "can0"
    cid, payload = first[2].split("#")
    assert len(cid) == 3 and int(cid, 16) in (0x100, 0x110, 0x111, 0x120)
    assert first[3] in ("R", "T")


def test_table_export_parquet_and_csv(hil_session, tmp_path, capsys):
    import pyarrow.parquet as pq

    s = open_session(hil_session)
    plant = s.topic("/plant/state")
    pq_out = tmp_path / "plant.parquet"
    assert cli.main(["log", "export", str(hil_session), "--format", "parquet", "--topic",
                     "/plant/state", "--out", str(pq_out)]) == 0
    table = pq.read_table(pq_out)
    assert table.column_names == ["t", *[f for f in plant.fields if f != "t"], "log_time"]
    for name in plant.fields:
        assert np.array_equal(table.column(name).to_numpy(), plant[name])
    assert np.array_equal(table.column("log_time").to_numpy(), plant.log_time)
    csv_out = tmp_path / "frames.csv"
    assert cli.main(["log", "export", str(hil_session), "--format", "csv", "--topic", "can",
                     "--out", str(csv_out)]) == 0
    with csv_out.open() as fh:
        rows = list(csv.DictReader(fh))
    frames = s.topic("can")
    assert len(rows) == len(frames)
    assert [float(r["t"]) for r in rows] == frames["t"].tolist()  # exact: repr round trip
    assert [int(r["data_3"]) for r in rows] == frames["data"][:, 3].tolist()
    assert [r["rx"] for r in rows][:4] == [str(int(v)) for v in frames["rx"][:4]]
    capsys.readouterr()
    d = tmp_path / "all"
    assert cli.main(["log", "export", str(hil_session), "--format", "parquet", "--out",
                     str(d), "--json"]) == 0
    written = json.loads(capsys.readouterr().out)["written"]
    assert {w["topic"] for w in written} == {n for n, i in s.topics.items()
                                             if i.fixed_size and i.count}
    assert all(pq.read_table(w["path"]).num_rows == w["rows"] for w in written)


def test_export_errors_are_named(hil_session, tmp_path, capsys):
    assert cli.main(["log", "export", str(hil_session), "--format", "parquet", "--topic",
                     "/nothing", "--out", str(tmp_path / "x.parquet")]) == 2
    assert "/nothing" in capsys.readouterr().err
    assert cli.main(["log", "export", str(tmp_path / "gone.mcap"), "--format", "asc"]) == 2


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_live_can_log_beside_the_session_equals_its_frames(hil_session, tmp_path, suffix):
    """``Recorder.create(can_log=…)``: the writer writes every recorded frame live through
    python-can's writer for the suffix; read back, it is the MCAP's /can/frames."""
    from pendhil.log import Recorder

    src = open_session(hil_session).topic("can")
    out = tmp_path / f"live{suffix}"
    with Recorder.create(tmp_path, scenario="live", can_log=out,
                         flush_interval=0.05) as rec:
        for t, cid, n, rx, cls, data in zip(src["t"], src["can_id"], src["dlc"], src["rx"],
                                            src["cls"], src["data"], strict=True):
            rec.can(float(t), int(cid), bytes(data[:n]), bool(rx), int(cls))
    (mcap,) = tmp_path.glob("*.mcap")
    ts, ids, data, rx = _frames(mcap)
    got = list(can.LogReader(str(out)))
    assert [m.arbitration_id for m in got] == list(ids) and len(got) == len(src)
    assert [bytes(m.data) for m in got] == data
    assert [m.is_rx for m in got] == list(rx)
    gt = np.array([m.timestamp for m in got])
    if suffix == ".asc":
        assert np.allclose(gt - gt[0], ts - ts[0], rtol=0, atol=1e-6)
    else:
        assert np.allclose(gt, ts, rtol=0, atol=1e-6)


def test_a_can_log_that_cannot_be_written_is_named(tmp_path):
    from pendhil.log import Recorder, SessionWriteError

    with pytest.raises(SessionWriteError, match="CAN log"):
        Recorder.create(tmp_path, scenario="x", can_log=tmp_path / "no" / "dir" / "a.log")
    assert not list(tmp_path.glob("*.mcap*"))


def test_a_numbered_channel_reaches_each_format(hil_session, tmp_path):
    """--channel can1 (what a session on can1 gets by default): candump writes the name,
    ASC and BLF the number (python-can's channel2int), each read back by python-can."""
    from pendhil.log.export.canlog import bus_channel

    assert bus_channel({"hil": {"channel": "vcan1"}}) == "vcan1"
    assert bus_channel({"hil": {"channel": "pendhil"}}) == 0  # the virtual bus: no number
    assert bus_channel({}) == 0
    for fmt, suffix, want in (("candump", ".log", "can1"), ("asc", ".asc", 1),
                              ("blf", ".blf", 1)):
        out = tmp_path / f"bus{suffix}"
        assert cli.main(["log", "export", str(hil_session), "--format", fmt, "--out",
                         str(out), "--channel", "can1"]) == 0
        assert {m.channel for m in can.LogReader(str(out))} == {want}, fmt


@pytest.mark.parametrize("ms", [0, 5, 42, 999])
def test_asc_header_times_have_three_digit_milliseconds(tmp_path, ms):
    """python-can writes an ASC header's milliseconds unpadded (5 ms as ``.5``, which
    every reader takes for 500 ms); the date line and the Triggerblock line say the
    session start to the millisecond, and the file reads back frame for frame."""
    from datetime import datetime

    from pendhil.log.export.canlog import set_asc_date

    start = datetime(2026, 12, 24, 1, 2, 3, ms * 1000)
    ns = int(start.timestamp()) * 10**9 + ms * 10**6
    path = tmp_path / "bus.asc"
    w = can.ASCWriter(str(path))
    set_asc_date(w, ns)
    w.on_message_received(can.Message(timestamp=ns / 1e9, arbitration_id=0x100,
                                      data=b"\x01\x02", is_extended_id=False))
    w.stop()
    lines = path.read_text().splitlines()
    fmt = "%a %b %d %H:%M:%S.%f %Y"
    assert datetime.strptime(lines[0][5:], fmt) == start
    trigger = next(x for x in lines if x.startswith("Begin Triggerblock "))
    assert datetime.strptime(trigger[len("Begin Triggerblock "):], fmt) == start
    got = list(can.LogReader(str(path)))
    assert len(got) == 1 and got[0].arbitration_id == 0x100 and bytes(got[0].data) == b"\x01\x02"
