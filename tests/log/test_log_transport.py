"""The recorder's transport: the ring wrapping and full, tick records against the
per-topic ones, a virtual-clock session chunked by session time, recovering nothing, the
git revision, the consumer's polling."""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from helpers.log_session import EST_FIELDS, as_steps
from pendhil.log import (
    NothingRecoveredError,
    Recorder,
    RecorderError,
    open_session,
    recover,
)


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


def test_an_installed_package_has_no_git_revision_even_inside_a_checkout(tmp_path,
                                                                        monkeypatch):
    """A virtual environment inside some project's git checkout: the pendhil installed
    there is not that project's commit, and no git is run for it."""
    import subprocess

    from pendhil.log.record import metadata

    def git(*a):
        subprocess.run(["git", *a], cwd=tmp_path, check=True, capture_output=True)

    pkg = tmp_path / ".venv" / "lib" / "python3.11" / "site-packages" / "pendhil"
    pkg.mkdir(parents=True)
    git("init", "-q")
    (tmp_path / "f.py").write_text("a = 1\n")
    git("add", "f.py")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x")
    assert len(metadata.git_revision(tmp_path)) == 40  # the project's own checkout

    def no_git(*a, **k):
        raise AssertionError("git started for an installed package")

    monkeypatch.setattr(metadata.subprocess, "Popen", no_git)
    metadata.prefetch_git_revision(pkg)
    assert metadata.git_revision(pkg) == ""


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
