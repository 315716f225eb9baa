"""The recorder and reader: exact round trip, independent decoding, names, bad input."""

from __future__ import annotations

import io
import json
import math
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from pendhil.log import (
    LogError,
    MissingTopicError,
    NothingRecoveredError,
    NotMcapError,
    Recorder,
    RecorderError,
    open_session,
    recover,
)

N = 1500
EST_FIELDS = ("x", "x_dot", "theta", "theta_dot", "force", "force_dot")


def as_steps(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What the session stores for a step topic recorded at ``t`` with ``values`` (rows):
    before each change, the value held until then at the change's time
    (pendhil.log.record.steps; the session's last sample time here is ``t[-1]``)."""
    want_t, want = [t[0]], [values[0]]
    for k in range(1, len(t)):
        if not np.array_equal(values[k], values[k - 1]):
            want_t.append(t[k])
            want.append(values[k - 1])
        want_t.append(t[k])
        want.append(values[k])
    return np.array(want_t), np.array(want)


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


def test_ring_wraps_many_times_and_long_events_survive(tmp_path):
    """A small ring (1024 slots) laps ~30 times; with on_full='wait' nothing is lost."""
    n = 10000
    text = "Ünïcode ✓ " + "x" * 300  # several ring slots per event
    rec = Recorder.create(tmp_path, scenario="wrap", nslots=1024, on_full="wait")
    for k in range(n):
        t = k * 1e-3
        rec.controller(t, float(k), -float(k), 0.5, k & 0xFFFF)
        rec.measurement(t, float(k), 0.0, 0.0, k % 3 == 0)
        rec.can(t, k & 0x7FF, bytes([k & 0xFF]) * (k % 9), bool(k % 2), 1)
        if k % 997 == 0:
            rec.event(t, "info", "wrap", f"{k}: {text}")
    s = open_session(rec.close())
    c = s.topic("controller")
    assert np.array_equal(c["u_req"], np.arange(n, dtype=float))
    assert np.array_equal(c["flags"], np.arange(n) & 0xFFFF)
    assert np.array_equal(s.topic("measurement")["valid"], np.arange(n) % 3 == 0)
    f = s.topic("can")
    assert [bytes(r[:d]) for r, d in zip(f["data"], f["dlc"], strict=True)] == \
        [bytes([k & 0xFF]) * (k % 9) for k in range(n)]
    assert [e["message"] for e in s.events()] == [f"{k}: {text}" for k in range(0, n, 997)]
    assert s.end["dropped"] == 0


def test_full_ring_drops_and_counts_without_blocking():
    """Ring level: with no consumer, records beyond the free slots are dropped and
    counted; a consumer then gets exactly the first ones, in order."""
    from pendhil.log.record.consumer import Consumer
    from pendhil.log.record.ring import MARGIN, Producer, ring_size
    from pendhil.log.topics import TOPICS

    buf = memoryview(bytearray(ring_size(1024)))
    prod = Producer(buf, 1024)  # drop mode
    k_timing = next(i for i, s in enumerate(TOPICS) if s.key == "timing")
    (timing,) = prod.writers_for([(k_timing, None, None)])
    for k in range(2000):
        timing(float(k), 0.0, 0.0, 0.0, False)
    kept = 1024 - MARGIN
    assert prod.state[2] == 2000 - kept
    got: list[np.ndarray] = []
    cons = Consumer(buf, 1024, lambda kinds, rows: got.append(rows[:, 8:16].copy()),
                    lambda sub, data: None)
    assert cons.drain() == kept
    t = np.concatenate(got).view("<f8").reshape(-1)
    assert np.array_equal(t, np.arange(kept, dtype=float))
    timing(5000.0, 0.0, 0.0, 0.0, False)  # room again after the consumer released slots
    assert cons.drain() == 1 and prod.state[2] == 2000 - kept


def test_unwritable_directory_is_a_recorder_error(tmp_path):
    f = tmp_path / "a-file"
    f.write_text("")
    with pytest.raises(RecorderError, match="cannot create a session file"):
        Recorder.create(f / "logs", writer="thread")


def test_tick_records_round_trip_and_equal_the_per_topic_records(tmp_path):
    """ONE tick-writer call per tick (all six tick topics) gives every value written, the
    same bytes as the per-topic methods, and decodes with mcap-ros2-support; topic and
    tick records of one topic mixed in a session keep their order."""
    DecoderFactory = pytest.importorskip("mcap_ros2.decoder").DecoderFactory  # the oracle
    rng = np.random.default_rng(7)
    n = 2500
    plant, meas, est = rng.normal(size=(n, 9)), rng.normal(size=(n, 3)), rng.normal(size=(n, 6))
    ctrl, dist, tim = rng.normal(size=(n, 3)), rng.normal(size=(n, 2)), rng.random((n, 3))
    valid, over = rng.random(n) > 0.2, rng.random(n) > 0.7
    flags = rng.integers(0, 2**32, n, dtype=np.uint64)
    t = np.arange(n) * 1e-3
    # the measurement keeps its own sample time: a rig samples 0.1–0.9 ms before the tick
    ts = t - rng.uniform(1e-4, 9e-4, n)
    keys = ("plant", "measurement", "estimate", "controller", "disturbance", "timing")
    paths = {}
    for mode in ("tick", "topic", "mixed"):
        # a small ring that laps: the tick slots wrap like the others
        rec = Recorder.create(tmp_path, scenario=mode, nslots=1024, flush_interval=0.01)
        tick = rec.tick_writer(*reversed(keys))  # the order given does not matter
        for k in range(n):
            tk = float(t[k])
            if mode == "tick" or (mode == "mixed" and k % 3 == 0):
                tick(tk, tuple(plant[k]), float(ts[k]), *meas[k], bool(valid[k]),
                     list(est[k]), *ctrl[k], int(flags[k]), *dist[k], *tim[k], bool(over[k]))
            else:
                rec.plant(tk, *plant[k])
                rec.measurement(float(ts[k]), *meas[k], bool(valid[k]))
                rec.estimate(tk, *est[k])
                rec.controller(tk, *ctrl[k], int(flags[k]))
                rec.disturbance(tk, *dist[k])
                rec.timing(tk, *tim[k], bool(over[k]))
        paths[mode] = rec.close("ok")
    s = open_session(paths["tick"])
    dist_t, dist_steps = as_steps(t, dist)
    assert s.end["dropped"] == 0 and s.message_count == 5 * n + len(dist_t)
    p = s.topic("plant")
    assert np.array_equal(p["t"], t)
    assert np.array_equal(np.column_stack([p[f] for f in p.fields[1:]]), plant)
    m = s.topic("measurement")
    assert np.array_equal(m["t"], ts) and np.array_equal(m.log_time - s.start_ns,
                                                         np.round(ts * 1e9).astype(np.int64))
    assert np.array_equal(np.column_stack([m["x"], m["theta"], m["force"]]), meas)
    assert np.array_equal(m["valid"], valid)
    e = s.topic("estimate")
    assert np.array_equal(np.column_stack([e[f] for f in EST_FIELDS]), est)
    c = s.topic("controller")
    assert np.array_equal(np.column_stack([c["u_req"], c["u_applied"], c["w"]]), ctrl)
    assert np.array_equal(c["flags"], flags)
    d = s.topic("disturbance")
    assert np.array_equal(np.column_stack([d["f_dist"], d["tau_dist"]]), dist_steps)
    assert np.array_equal(d.t, dist_t)
    tm = s.topic("timing")
    assert np.array_equal(np.column_stack([tm["lateness"], tm["cycle"], tm["latency"]]), tim)
    assert np.array_equal(tm["overrun"], over) and np.array_equal(tm.log_time, p.log_time)
    others = {mode: open_session(paths[mode]) for mode in ("topic", "mixed")}
    for key in keys:
        a = s.topic(key)
        for o in others.values():
            b = o.topic(key)
            assert a.data.tobytes() == b.data.tobytes()
            assert np.array_equal(a.log_time - s.start_ns, b.log_time - o.start_ns)
    with open(paths["mixed"], "rb") as fh:  # the independent decoder, in file order
        r = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        got: dict[str, list] = {}
        for _s, channel, _m, dec in r.iter_decoded_messages(log_time_order=True):
            got.setdefault(channel.topic, []).append(dec)
    assert [x.t for x in got["/plant/state"]] == list(t)
    assert [x.friction for x in got["/plant/state"]] == list(plant[:, 8])
    assert [x.valid for x in got["/measurement"]] == list(valid)
    assert [x.force_dot for x in got["/estimate"]] == list(est[:, 5])
    assert [x.flags for x in got["/controller"]] == [int(f) for f in flags]
    assert [x.tau_dist for x in got["/disturbance"]] == list(dist_steps[:, 1])
    assert [x.overrun for x in got["/loop/timing"]] == list(over)


def test_tick_writer_names_bad_topics_and_is_silent_after_close(tmp_path):
    rec = Recorder.create(tmp_path, writer="thread")
    with pytest.raises(RecorderError, match="subset"):
        rec.tick_writer("measurement", "can")  # CAN frames come several per tick
    with pytest.raises(RecorderError, match="subset"):
        rec.tick_writer("nonsense")
    tick = rec.tick_writer("measurement", "controller")
    assert rec.tick_writer("controller", "measurement") is tick
    tick(0.0, 0.0, 1.0, 2.0, 3.0, True, 0.1, 0.2, 0.3, 5)
    s = open_session(rec.close())
    tick(0.001, 0.001, 1.0, 2.0, 3.0, True, 0.1, 0.2, 0.3, 5)  # after close: ignored
    rec.tick_writer("measurement")(0.002, 0.002, 1.0, 2.0, 3.0, True)
    assert len(s.topic("measurement")) == 1 and s.topic("controller")["flags"][0] == 5


def test_virtual_clock_session_is_chunked_by_session_time(tmp_path):
    """12 s of a 1 kHz virtual-clock session written in a fraction of a wall second (the
    wall-time flush never fires: flush_interval 1 s): chunks every ≤ 1 s of session time
    or 256 KiB, so a file cut at 60 % still recovers every chunk that lies before the cut.

    The oracle is mcap's own stream reader on the cut bytes (it yields the messages of
    every complete chunk, then stops at the torn one), and the chunk index of the intact
    file for the ≤ 1 s span: not a byte-proportional guess, which the summary section and
    the varying compression ratio make flaky."""
    n = 12000
    with Recorder.create(tmp_path, scenario="virtual", clock="virtual",
                         flush_interval=1.0) as rec:
        for k in range(n):
            tk = k * 1e-3
            rec.plant(tk, *([0.1 * k] * 9))
            rec.controller(tk, 0.0, 0.0, 0.0, 0)
        path = rec.close("ok", {"ticks": n})
    s = open_session(path)
    assert s.topic("plant").t[-1] == pytest.approx(11.999)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 12
    spans = [(c.message_end_time - c.message_start_time) * 1e-9
             for c in summary.chunk_indexes]
    assert max(spans) <= 1.0 + 1e-9
    plant_ch = next(c.id for c in summary.channels.values() if c.topic == "/plant/state")

    data = path.read_bytes()
    cut_at = len(data) * 6 // 10
    part = tmp_path / "cut.mcap.part"
    part.write_bytes(data[:cut_at])
    expected = 0
    try:
        for record in StreamReader(io.BytesIO(data[:cut_at]), skip_magic=False).records:
            if isinstance(record, Message) and record.channel_id == plant_ch:
                expected += 1
    except Exception:  # noqa: BLE001 - the torn chunk ends mcap's stream, as intended
        pass
    complete = [c for c in summary.chunk_indexes
                if c.chunk_start_offset + c.chunk_length <= cut_at]
    assert len(complete) >= 5  # the cut really falls in the middle of the data
    cut = open_session(part)
    got = cut.topic("plant").t
    assert len(got) == expected > 0
    # what is lost is the torn chunk (≤ 1 s) and everything after the cut, nothing more
    t0_ns = summary.chunk_indexes[0].message_start_time  # the sample at t = 0
    assert got[-1] >= (complete[-1].message_end_time - t0_ns) * 1e-9 - 1e-9
    out, _ = recover(part)
    assert len(open_session(out).topic("plant").t) == len(got)


def test_recover_with_nothing_readable_raises_and_writes_nothing(tmp_path):
    with Recorder.create(tmp_path, scenario="empty", clock="virtual") as rec:
        rec.plant(0.0, *([1.0] * 9))
        path = rec.close("ok", {})
    from pendhil.log.mcap.scan import scan

    data = path.read_bytes()
    sr, _ = scan(path)
    # cut just after the header, metadata and schemas: before the one message chunk
    cut = min(c.offset for c in sr.chunks)
    part = tmp_path / "head.mcap.part"
    part.write_bytes(data[:cut])
    with pytest.raises(NothingRecoveredError, match="0 messages"):
        recover(part)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([path.name, part.name])


def test_git_revision_marks_a_dirty_tree(tmp_path):
    import subprocess

    from pendhil.log.record.metadata import git_revision

    def git(*a):
        subprocess.run(["git", *a], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "f.py").write_text("a = 1\n")
    git("add", "f.py")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x")
    rev = git_revision(tmp_path)
    assert len(rev) == 40 and not rev.endswith("-dirty")
    (tmp_path / "f.py").write_text("a = 2\n")
    assert git_revision(tmp_path) == rev + "-dirty"
    assert git_revision(tmp_path.parent / "nonexistent-dir") == ""


def test_run_consumer_polls_between_partial_drains(monkeypatch) -> None:
    """A drain that finds only a few slots (the HIL loop records every ms) is followed by
    a ``poll`` sleep: the writer takes batches instead of draining back to back (a busy
    writer made the real-time rig thread of the recording process wake late); a full batch
    (a backlog) is drained again at once. The sleeps are counted, not timed (a loaded CI
    machine makes wall-clock bounds flaky)."""
    from pendhil.log.record import drain as writer_mod

    sleeps: list[float] = []
    monkeypatch.setattr(writer_mod.time, "sleep", sleeps.append)

    class _Writer:
        close_request: dict[str, object] | None = None
        persisted_t = 0.0
        pending = False
        error = None

        def flush(self) -> None:
            pass

    def run(n_per_drain: int | None) -> tuple[list[float], int]:
        sleeps.clear()
        w = _Writer()
        calls = []

        class _Consumer:
            nslots = 1 << 15
            producer_waiting = False

            def publish(self, persisted_t: float, all_on_disk: bool) -> None:
                pass

            def drain(self, limit: int = 8192) -> int:
                calls.append(limit)
                if len(calls) >= 5:
                    w.close_request = {"status": "ok"}
                return limit if n_per_drain is None else n_per_drain

        status, _, _ = writer_mod.run_consumer(w, _Consumer(), 0.5,  # type: ignore[arg-type]
                                               poll=0.02)
        assert status == "ok"
        return list(sleeps), len(calls)

    slept, calls = run(3)
    assert calls == 5 and slept == [0.02] * 4
    slept, calls = run(None)  # a backlog: no sleeps
    assert calls == 5 and slept == []
