"""The recorder and reader: exact round trip, independent decoding, names, bad input (the
ring, tick records, chunking, recovery of nothing, git revision: test_log_transport.py)."""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from helpers.log_session import EST_FIELDS, as_steps
from pendhil.log import (
    LogError,
    MissingTopicError,
    NotMcapError,
    Recorder,
    RecorderError,
    open_session,
    recover,
)

N = 1500


def _record(tmp_path, writer="process", n=N, seed=1):
    """Record n ticks of random values on every topic; return (path, what was written)."""
    rng = np.random.default_rng(seed)
    plant = rng.normal(size=(n, 9))
    meas = rng.normal(size=(n, 3))
    valid = rng.random(n) > 0.1
    est = rng.normal(size=(n, 6))
    ctrl = rng.normal(size=(n, 3))
    flags = rng.integers(0, 32, n)
    dist = rng.normal(size=(n, 2))
    can_id = rng.integers(0, 0x7FF, n)
    can_data = [bytes(rng.integers(0, 256, k % 9).astype(np.uint8)) for k in range(n)]
    timing = rng.random((n, 3)) * 1e-3
    over = rng.random(n) > 0.9
    t = np.arange(n) * 1e-3
    meta = {"ts": 1e-3, "poles": [-20.0, complex(-3, 2)],
            "gains": {"Kp": [1 / 3, -2e-17, 6.1068e5], "KI": [math.pi]},
            "plant": {"m_s": 0.91, "friction": "stribeck"}}
    att = {"scenario.toml": b"duration = 1.5\n[controller]\nkind = 'statepi'\n"}
    with Recorder.create(tmp_path, scenario="round trip/ü", metadata=meta,
                         attachments=att, writer=writer, flush_interval=0.01) as rec:
        for k in range(n):
            tk = float(t[k])
            rec.plant(tk, *plant[k])
            rec.measurement(tk, *meas[k], bool(valid[k]))
            rec.estimate(tk, *est[k])
            rec.controller(tk, *ctrl[k], int(flags[k]))
            rec.disturbance(tk, *dist[k])
            rec.can(tk, int(can_id[k]), can_data[k], k % 2 == 0, k % 5)
            rec.timing(tk, *timing[k], bool(over[k]))
            if k % 500 == 7:
                rec.event(tk, "warning", "safety", f"event at tick {k}")
            if k % 100 == 99:
                time.sleep(0.005)  # several flush intervals: several chunks
        path = rec.close("ok", {"ticks": n})
    wrote = dict(t=t, plant=plant, meas=meas, valid=valid, est=est, ctrl=ctrl, flags=flags,
                 dist=dist, can_id=can_id, can_data=can_data, timing=timing, over=over,
                 meta=meta, att=att)
    return path, wrote


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return _record(tmp_path_factory.mktemp("rt"))


def test_round_trip_every_value(recorded):
    path, w = recorded
    assert path.name.endswith("-round_trip.mcap") and path.exists()
    assert not path.with_name(path.name + ".part").exists()
    s = open_session(path)
    assert s.complete and s.status == "ok" and s.scenario == "round trip/ü"
    p = s.topic("plant")
    assert np.array_equal(p["t"], w["t"])
    names = ["x", "x_dot", "theta", "theta_dot", "force", "force_dot", "p_a", "p_b",
             "friction"]
    assert np.array_equal(np.column_stack([p[f] for f in names]), w["plant"])
    m = s.topic("/measurement")
    assert np.array_equal(np.column_stack([m["x"], m["theta"], m["force"]]), w["meas"])
    assert np.array_equal(m["valid"], w["valid"])
    e = s.topic("estimate")
    assert np.array_equal(np.column_stack([e[f] for f in EST_FIELDS]), w["est"])
    c = s.topic("controller")
    assert np.array_equal(np.column_stack([c["u_req"], c["u_applied"], c["w"]]), w["ctrl"])
    assert np.array_equal(c["flags"], w["flags"])
    d = s.topic("disturbance")
    want_t, want = as_steps(w["t"], w["dist"])
    assert np.array_equal(np.column_stack([d["f_dist"], d["tau_dist"]]), want)
    assert np.array_equal(d.t, want_t)
    f = s.topic("can")
    assert np.array_equal(f["can_id"], w["can_id"])
    assert [bytes(row[:n]) for row, n in zip(f["data"], f["dlc"], strict=True)] == \
        w["can_data"]
    assert np.array_equal(f["rx"], np.arange(N) % 2 == 0)
    assert np.array_equal(f["cls"], np.arange(N) % 5)
    tm = s.topic("timing")
    assert np.array_equal(np.column_stack([tm["lateness"], tm["cycle"], tm["latency"]]),
                          w["timing"])
    assert np.array_equal(tm["overrun"], w["over"])
    # log_time = start_ns + round(t·1e9)
    assert np.array_equal(p.log_time, s.start_ns + np.round(w["t"] * 1e9).astype(np.int64))
    ev = s.events()
    assert [e["message"] for e in ev] == [f"event at tick {k}" for k in (7, 507, 1007)]
    assert ev[1]["t"] == pytest.approx(0.507) and ev[1]["level"] == "warning"
    # metadata at full precision, attachment byte for byte, end record
    assert s.meta("gains", "Kp") == w["meta"]["gains"]["Kp"]
    assert s.meta("gains", "KI") == [math.pi]
    assert s.meta("session", "ts") == 1e-3
    assert s.meta("session", "poles") == [-20.0, [-3.0, 2.0]]
    assert s.metadata["plant"]["friction"] == "stribeck"
    assert s.meta("session", "pendhil_version")
    assert s.attachments == w["att"]
    assert s.end["status"] == "ok" and s.end["counts"] == {"ticks": N}
    assert s.end["dropped"] == 0 and s.end["messages"]["/plant/state"] == N


def test_time_window(recorded):
    path, w = recorded
    s = open_session(path)
    win = s.topic("plant", t0=0.5, t1=0.6)
    sel = (w["t"] >= 0.5) & (w["t"] <= 0.6)
    assert np.array_equal(win["x"], w["plant"][sel, 0])
    assert len(s.events(t0=0.5, t1=0.6)) == 1


def test_independent_decoders(recorded):
    """mcap's own reader + mcap-ros2-support decode our cdr messages; events are JSON
    with the exact foxglove.Log fields."""
    DecoderFactory = pytest.importorskip("mcap_ros2.decoder").DecoderFactory  # the oracle
    path, w = recorded
    with open(path, "rb") as fh:  # every record parses, chunk and summary CRCs hold
        kinds = {type(r).__name__ for r in StreamReader(fh, validate_crcs=True).records}
    assert {"Chunk", "MessageIndex", "ChunkIndex", "Statistics", "Footer"} <= kinds or \
        {"Message", "MessageIndex", "ChunkIndex", "Statistics", "Footer"} <= kinds
    with open(path, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        summary = r.get_summary()
        n_dist = len(as_steps(w["t"], w["dist"])[0])
        assert summary is not None and summary.statistics.message_count == 6 * N + n_dist + 3
        got = {}
        topics = ["/plant/state", "/measurement", "/estimate", "/controller", "/disturbance",
                  "/can/frames", "/loop/timing"]
        for schema, channel, _msg, dec in r.iter_decoded_messages(topics=topics):
            got.setdefault(channel.topic, []).append(dec)
            assert schema.encoding == "ros2msg"
        assert all(len(got[t]) == (n_dist if t == "/disturbance" else N) for t in topics)
        assert [m.valid for m in got["/measurement"]] == list(w["valid"])
        assert [m.force_dot for m in got["/estimate"]] == list(w["est"][:, 5])
        assert [m.tau_dist for m in got["/disturbance"]] == list(
            as_steps(w["t"], w["dist"])[1][:, 1])
        assert [m.overrun for m in got["/loop/timing"]] == list(w["over"])
        assert [m.latency for m in got["/loop/timing"]] == list(w["timing"][:, 2])
        p = got["/plant/state"]
        assert [m.theta for m in p] == list(w["plant"][:, 2])
        assert [m.friction for m in p] == list(w["plant"][:, 8])
        assert [m.flags for m in got["/controller"]] == list(w["flags"])
        cf = got["/can/frames"]
        assert [bytes(m.data[:m.dlc]) for m in cf] == w["can_data"]
        events = list(r.iter_messages(topics=["/events"]))
        assert len(events) == 3
        for schema, channel, msg in events:
            assert schema.name == "foxglove.Log" and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            doc = json.loads(msg.data)
            required = json.loads(schema.data)["required"]
            assert sorted(doc) == sorted(required)
            assert doc["level"] == 3  # WARNING
            ns = doc["timestamp"]["sec"] * 10**9 + doc["timestamp"]["nsec"]
            assert ns == msg.log_time


def test_thread_writer_gives_the_same_data(tmp_path, recorded):
    path_p, _ = recorded
    path_t, _ = _record(tmp_path, writer="thread")
    a, b = open_session(path_p), open_session(path_t)
    for topic in ("plant", "controller", "can", "timing"):
        assert np.array_equal(a.topic(topic).data, b.topic(topic).data)


def test_names_are_unique_and_never_overwrite(tmp_path):
    r1 = Recorder.create(tmp_path, scenario="same", writer="thread")
    r2 = Recorder.create(tmp_path, scenario="same", writer="thread")
    assert r1.part_path != r2.part_path
    p1, p2 = r1.close(), r2.close()
    assert p1 != p2 and p1.exists() and p2.exists()
    # a file already holding the name a new session would get is left alone
    stamp_name = p1.name
    r3 = Recorder.create(tmp_path, scenario="same", writer="thread")
    (tmp_path / r3.part_path.name[:-len(".part")]).write_bytes(b"precious")
    p3 = r3.close()
    assert p3.read_bytes()[:8] == b"\x89MCAP0\r\n"
    assert (tmp_path / r3.part_path.name[:-len(".part")]).read_bytes() == b"precious"
    assert stamp_name != p3.name


def test_context_manager_keeps_data_and_marks_error(tmp_path):
    with pytest.raises(ZeroDivisionError) as info, \
            Recorder.create(tmp_path, scenario="boom", writer="thread") as rec:
        rec.timing(0.0, 0.0, 1e-3, 0.0, False)
        rec.timing(0.001, 0.0, 1e-3, 0.0, True)
        1 / 0  # noqa: B018
    (path,) = tmp_path.glob("*.mcap")
    s = open_session(path)
    assert s.status == "error" and len(s.topic("timing")) == 2
    assert "ZeroDivisionError" in s.end["counts"]["reason"]
    assert any(e["level"] == "error" for e in s.events())
    (note,) = info.value.__notes__
    assert note.startswith(f"pendhil: session saved (error): {path} (")


def test_context_manager_marks_ctrl_c_interrupted(tmp_path):
    with pytest.raises(KeyboardInterrupt), \
            Recorder.create(tmp_path, scenario="ctrl-c", writer="thread") as rec:
        rec.timing(0.0, 0.0, 1e-3, 0.0, False)
        raise KeyboardInterrupt
    (path,) = tmp_path.glob("*.mcap")
    s = open_session(path)
    assert s.status == "interrupted" and len(s.topic("timing")) == 1
    assert "Ctrl-C" in s.end["counts"]["reason"]


def test_recorder_rejects_bad_arguments(tmp_path):
    with pytest.raises(RecorderError, match="clock"):
        Recorder.create(tmp_path, clock="sundial")
    with pytest.raises(RecorderError, match="reserved"):
        Recorder.create(tmp_path, metadata={"end": {}}, writer="thread")
    rec = Recorder.create(tmp_path, writer="thread")
    with pytest.raises(RecorderError, match="level"):
        rec.event(0.0, "loud", "x", "y")
    rec.close()
    rec.plant(0.0, *([0.0] * 9))  # after close: ignored, no error
    assert not list(tmp_path.glob("*.part"))


def test_not_mcap_and_missing_file(tmp_path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("this is not a log\n")
    with pytest.raises(NotMcapError, match="not an MCAP file"):
        open_session(bad)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(NotMcapError):
        open_session(empty)
    with pytest.raises(LogError, match="no such session file"):
        open_session(tmp_path / "nope.mcap")


def test_truncated_file_reads_what_is_there_and_recovers(tmp_path, recorded):
    path, w = recorded
    data = path.read_bytes()
    full = open_session(path).topic("plant").data
    for cut in (len(data) - 50, len(data) * 2 // 3):
        part = tmp_path / f"cut{cut}.mcap.part"
        part.write_bytes(data[:cut])
        s = open_session(part)
        assert not s.complete and s.problems
        got = s.topic("plant").data
        assert 0 < len(got) and np.array_equal(got, full[:len(got)])
        out, _ = recover(part)
        assert out.name == f"cut{cut}.mcap"
        r = open_session(out)
        assert r.complete and r.status in ("ok", "recovered")
        assert np.array_equal(r.topic("plant").data, got)
        with open(out, "rb") as fh:  # the mcap library reads the recovered file too
            n = sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages())
        with open(out, "rb") as fh:
            assert sum(1 for _ in StreamReader(fh, validate_crcs=True).records) > 0
        assert n == sum(i.count for i in s.topics.values())
    with pytest.raises(LogError, match="already a complete"):
        recover(path)


def test_missing_topic_names_what_exists(tmp_path):
    rec = Recorder.create(tmp_path, writer="thread")
    rec.timing(0.0, 0.0, 1e-3, 0.0, False)
    s = open_session(rec.close())
    with pytest.raises(MissingTopicError, match=r"no messages on /plant/state.*loop/timing"):
        s.topic("plant")
    with pytest.raises(MissingTopicError, match="no field"):
        s.topic("timing")["nonsense"]
