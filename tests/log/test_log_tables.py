"""Tables that keep what pendhil knows: units, the session's metadata, the control cycle.

Read back with the tools users reach for — pyarrow, pandas, polars and duckdb — from a
real-time ``pendhil hil`` session (its ``/measurement`` carries the rig's sample time, not
the tick's, so only the cycle key joins it to ``/controller``). The join is checked
against the bus itself, decoded by cantools from the DBC: tick k's measurement is the
newest Encoder frame received before the k-th valve command was sent, and its u_applied
is that command's voltage.
"""

from __future__ import annotations

import json
from pathlib import Path

import cantools
import numpy as np
import pyarrow.parquet as pq
import pytest

from pendhil import cli
from pendhil.can.contract import VALVE_NEUTRAL
from pendhil.log import open_session
from pendhil.log.errors import MissingTopicError
from pendhil.log.topics import TOPIC_BY_KEY

DBC = Path(__file__).parents[2] / "drivers" / "pendulum.dbc"


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    d = tmp_path_factory.mktemp("rt")
    assert cli.main(["hil", "--duration", "0.4", "--out", str(d)]) == 0
    (path,) = d.glob("*.mcap")
    return open_session(path)


def _export(s, tmp_path, topic, fmt="parquet"):
    out = tmp_path / f"{topic.strip('/').replace('/', '_')}.{fmt}"
    assert cli.main(["log", "export", str(s.path), "--format", fmt, "--topic", topic,
                     "--out", str(out)]) == 0
    return out


def test_the_cycle_joins_measurement_and_controller_as_on_the_bus(session, tmp_path):
    pd = pytest.importorskip("pandas")  # a reader users reach for
    s = session
    m, c = s.topic("measurement"), s.topic("controller")
    assert np.any(m.t != c.t)  # real time: the sample time is not the tick's
    table = pd.read_parquet(_export(s, tmp_path, "session"))
    assert list(table["cycle"]) == list(range(len(c)))
    # the bus, decoded by cantools: the k-th ValveCmd sent, the Encoder frames before it
    db = cantools.database.load_file(str(DBC))
    valve, enc = db.get_message_by_name("ValveCmd"), db.get_message_by_name("Encoder")
    f = s.topic("can")
    order = np.argsort(f.seq)  # recording order
    last_x, sent = None, []
    for k in order:
        cid, rx, data = int(f["can_id"][k]), bool(f["rx"][k]), bytes(f["data"][k])
        if rx and cid == enc.frame_id:
            last_x = enc.decode(data[:8], decode_choices=False)["Position"]
        elif not rx and cid == valve.frame_id:
            d = valve.decode(data[:valve.length], decode_choices=False)
            sent.append((last_x, d["Voltage"], d["Enable"]))
    # the controller ends every session with one SAFE command (Enable 0, neutral) after
    # its last tick
    assert sent[-1][2] == 0 and sent[-1][1] == pytest.approx(VALVE_NEUTRAL)
    sent = [(x, v) for x, v, _enable in sent[:-1]]
    assert len(sent) == len(table)
    bus_x = np.array([np.nan if x is None else x for x, _v in sent])
    bus_u = np.array([v for _x, v in sent]) - VALVE_NEUTRAL
    known = np.isfinite(bus_x)
    assert known.sum() > 0.9 * len(table)
    np.testing.assert_allclose(table["measurement_x"][known], bus_x[known], atol=1e-12)
    np.testing.assert_allclose(table["controller_u_applied"], bus_u, atol=1e-4 + 1e-9)
    # the per-topic tables carry the same key: duckdb joins them exactly
    duckdb = pytest.importorskip("duckdb")
    pm, pc = _export(s, tmp_path, "/measurement"), _export(s, tmp_path, "/controller")
    rows = duckdb.sql(f"SELECT c.cycle, m.x FROM '{pc}' c JOIN '{pm}' m USING (cycle) "
                      "ORDER BY c.cycle").fetchall()
    assert [r[0] for r in rows] == list(range(len(c)))
    np.testing.assert_array_equal([r[1] for r in rows], table["measurement_x"])
    # (joining on time instead pairs a tick with the wrong sample whenever a sample's
    # rig time lands after its tick's host time: it depends on the run's timing, so it is
    # not asserted here; the cycle key above is exact whatever the timing)


def test_parquet_carries_units_and_the_session(session, tmp_path):
    s = session
    path = _export(s, tmp_path, "/plant/state")
    schema = pq.read_schema(path)
    spec = TOPIC_BY_KEY["plant"]
    for name, unit in spec.units.items():
        assert schema.field(name).metadata[b"unit"].decode() == unit
    assert schema.field("log_time").metadata[b"unit"] == b"ns since the Unix epoch"
    meta = {k.decode(): v.decode() for k, v in schema.metadata.items()}
    assert meta["pendhil.topic"] == "/plant/state" and meta["pendhil.source"] == s.path.name
    assert json.loads(meta["pendhil.metadata"]) == s.metadata
    assert meta["pendhil.schema"] == s.schema_text("/plant/state")
    duckdb = pytest.importorskip("duckdb")
    kv = dict(duckdb.sql(f"SELECT decode(key), decode(value) FROM "
                         f"parquet_kv_metadata('{path}')").fetchall())
    assert json.loads(kv["pendhil.metadata"])["controller"]["Kp"] == \
        s.metadata["controller"]["Kp"]
    pl = pytest.importorskip("polars")
    df = pl.read_parquet(path)
    np.testing.assert_array_equal(df["theta"].to_numpy(), s.topic("plant")["theta"])


def test_csv_has_a_csvw_sidecar(session, tmp_path):
    pd = pytest.importorskip("pandas")  # a reader users reach for
    s = session
    path = _export(s, tmp_path, "/controller", "csv")
    side = json.loads(path.with_name(path.name + "-metadata.json").read_text())
    assert side["@context"] == "http://www.w3.org/ns/csvw" and side["url"] == path.name
    cols = {c["name"]: c for c in side["tableSchema"]["columns"]}
    df = pd.read_csv(path)
    assert list(cols) == list(df.columns)
    assert cols["u_req"]["schema:unitText"] == "V" and cols["t"]["schema:unitText"] == "s"
    assert cols["cycle"]["datatype"] == "integer" and cols["u_req"]["datatype"] == "double"
    assert side["notes"][0]["metadata"] == s.metadata
    np.testing.assert_array_equal(df["u_req"], s.topic("controller")["u_req"])


def test_events_export(session, tmp_path):
    pd = pytest.importorskip("pandas")  # a reader users reach for
    s = session
    for fmt in ("parquet", "csv"):
        path = _export(s, tmp_path, "/events", fmt)
        df = pd.read_parquet(path) if fmt == "parquet" else pd.read_csv(path)
        ev = s.events()
        assert list(df["message"]) == [e["message"] for e in ev]
        assert list(df["level"]) == [e["level"] for e in ev]
        np.testing.assert_array_equal(df["t"], [e["t"] for e in ev])


def test_can_frames_go_into_pandas(session):
    pytest.importorskip("pandas")
    f = session.topic("can")
    df = f.to_pandas()
    assert len(df) == len(f)
    for k in range(8):
        np.testing.assert_array_equal(df[f"data_{k}"], f["data"][:, k])
    np.testing.assert_array_equal(df["can_id"], f["can_id"])


def test_a_wrong_topic_names_the_topics(session):
    with pytest.raises(MissingTopicError) as e:
        session.topic("rig")
    text = str(e.value)
    assert "did you mean /rig/status" in text and "/plant/state" in text and "key plant" in text
