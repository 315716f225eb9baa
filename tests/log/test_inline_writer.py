"""The inline writer (a virtual-clock session written by the recording thread itself, the
co-simulation's fast path) gives what the writer process gives: the same run recorded
both ways, every message decoded by the mcap library's reader and mcap-ros2-support (the
oracles, not pendhil's reader), the same schemas, channels, metadata, attachments and
statistics; tick rows become byte for byte the messages the ring's tick records give; an
interrupt never cuts a chunk in half."""

from __future__ import annotations

import json
import os
import signal
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from helpers.scenarios import DEFAULT_TOML
from pendhil.cosim.master import end_record, prepare
from pendhil.cosim.session import simulate
from pendhil.log import Recorder, RecorderError, open_session
from pendhil.log.mcap.records import message_records
from pendhil.log.record.batch import topic_payloads
from pendhil.log.record.chunkfile import SESSION_CHUNK_S
from pendhil.log.record.ring import Producer, ring_size
from pendhil.log.record.tickblock import TickBlock, log_times
from pendhil.log.record.writer import SessionWriter
from pendhil.log.topics import TOPIC_BY_KEY
from pendhil.scenario import parse_scenario

TICK_KEYS = ("plant", "measurement", "estimate", "controller")


def _scenario(duration: float) -> Any:
    """The shipped default scenario (its torque pulse at 4 s, stored as steps) cut short."""
    doc = tomllib.loads(DEFAULT_TOML.read_text())
    doc["duration"] = duration
    return parse_scenario(doc, name="default")


def _record(out: Path, writer: str, loop: str, progress: bool) -> Path:
    """One run of the scenario recorded with ``writer``, as cosim.master records it."""
    sc = _scenario(4.3)
    (built,) = prepare(sc).runs
    rec = Recorder.create(out, scenario=sc.session_name(built.run),
                          metadata=built.metadata(),
                          attachments={"scenario.toml": sc.source or ""}, clock="virtual",
                          writer=writer)  # type: ignore[arg-type]
    res = simulate(built, recorder=rec, loop=loop,  # type: ignore[arg-type]
                   progress=(lambda _n: None) if progress else None)
    assert res.status == "ok"
    return rec.close("ok", end_record(res))


def _decoded(path: Path) -> dict[str, Any]:
    """Everything a reader gets from the file, through mcap's reader and mcap-ros2-support:
    per topic the (log_time − session start, fields) of each message in file order, the
    schemas and channels, metadata, attachments and statistics."""
    DecoderFactory = pytest.importorskip("mcap_ros2.decoder").DecoderFactory  # the oracle
    out: dict[str, Any] = {"messages": {}}
    decoders: dict[int, Any]
    with open(path, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
        start = int(meta["session"]["start_ns"])
        factory, decoders = DecoderFactory(), {}
        for schema, channel, msg in r.iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                doc = json.loads(msg.data)
                doc["timestamp"] = (doc["timestamp"]["sec"] * 10**9
                                    + doc["timestamp"]["nsec"] - start)
                fields: Any = doc
            else:
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding,
                                                               schema)
                dec = decoders[channel.id](msg.data)
                names = [n for n, _ in TOPIC_BY_KEY_BY_TOPIC[channel.topic].fields]
                fields = tuple(_plain(getattr(dec, n)) for n in names)
            out["messages"].setdefault(channel.topic, []).append(
                (msg.log_time - start, msg.publish_time - msg.log_time, fields))
        summary = r.get_summary()
        assert summary is not None and summary.statistics is not None
        st = summary.statistics
        out["statistics"] = (st.message_count, dict(st.channel_message_counts),
                             st.message_start_time - start, st.message_end_time - start,
                             st.channel_count, st.schema_count, st.attachment_count,
                             st.metadata_count)
        assert st.chunk_count == len(summary.chunk_indexes) > 0
        out["channels"] = sorted((c.id, c.topic, c.message_encoding, c.schema_id)
                                 for c in summary.channels.values())
        out["schemas"] = sorted((s.id, s.name, s.encoding, s.data)
                                for s in summary.schemas.values())
        out["attachments"] = [(a.name, a.media_type, a.data, a.log_time - start)
                              for a in r.iter_attachments()]
    for name, drop in (("session", ("start_ns", "start_utc", "writer")), ("end", ("end_ns",))):
        for key in drop:
            meta[name].pop(key)
    out["metadata"] = meta
    return out


def _plain(v: Any) -> Any:
    return list(v) if isinstance(v, (list, tuple, bytes, np.ndarray)) else v


TOPIC_BY_KEY_BY_TOPIC = {spec.topic: spec for spec in TOPIC_BY_KEY.values()}


@pytest.mark.parametrize(("loop", "progress"), [("native", True), ("native", False),
                                                ("python", False)])
def test_inline_writer_gives_what_the_writer_process_gives(tmp_path, loop, progress):
    """Native loop with a progress bar (tick rows 100 at a time), without (whole chunks
    of the C loop), the Python loop (its tick writer, one record a tick): the same
    messages (topic, log time, every field), events, steps of the torque pulse, schemas,
    channels, metadata, attachments and statistics, CRCs valid."""
    a = _decoded(_record(tmp_path / "process", "process", loop, progress))
    b = _decoded(_record(tmp_path / "inline", "inline", loop, progress))
    assert set(a["messages"]) == {"/plant/state", "/measurement", "/estimate",
                                  "/controller", "/disturbance", "/events"}
    assert len(a["messages"]["/plant/state"]) == 4301
    assert len(a["messages"]["/disturbance"]) == 6  # start, 2 × 2 at the pulse's edges, end
    for topic in a["messages"]:
        assert a["messages"][topic] == b["messages"][topic], topic
    for key in ("statistics", "channels", "schemas", "attachments", "metadata"):
        assert a[key] == b[key], key


def _columns(n: int, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, tuple]]:
    t = np.arange(n) * 1e-3
    tm = np.where(rng.random(n) < 0.1, t, t - 2e-4)
    return t, {"plant": (rng.normal(size=(n, 9)),),
               "measurement": (tm, rng.normal(size=(n, 3)), rng.integers(0, 3, n)),
               "estimate": (rng.normal(size=(n, 6)),),
               "controller": (rng.normal(size=n), rng.normal(size=n), rng.normal(size=n),
                              rng.integers(0, 32, n))}


@pytest.mark.parametrize("keys", [TICK_KEYS, ("plant", "measurement", "controller"),
                                  ("measurement",), ("timing", "controller")])
def test_tick_block_records_are_the_ring_records_messages(keys):
    """The inline path's message records, built in place from the columns (in pieces of
    several calls, sealed twice), equal byte for byte those the writer builds from the
    tick records Producer.tick_rows packs for the same columns (the valid flag 2 is True
    and the overrun 3 too, as struct packs them), log times included (the measurement's
    from its own sample time, a NaN one at the session start)."""
    n, start = 700, 1_700_000_000_123_456_789
    t, parts = _columns(n, np.random.default_rng(3))
    parts["measurement"][0][5] = np.nan
    parts["timing"] = (np.full(n, 1e-5), np.full(n, 1e-3), np.full(n, 2e-4),
                       np.arange(n) % 4)
    parts = {k: parts[k] for k in keys}
    ring = bytearray(ring_size(1 << 10))
    Producer(ring, 1 << 10).tick_rows(keys, t, parts)
    slots = np.frombuffer(bytes(ring), dtype=np.uint8, offset=64).reshape(-1, 256)[:n]
    kinds = slots[:, 0:4].copy().view("<u4").reshape(n)
    want = {}
    for k, payload in topic_payloads(kinds, slots):
        lt = log_times(start, payload[:, 4:12].copy().view("<f8").reshape(n))
        want[k + 1] = (lt, message_records(k + 1, lt, payload))
    block = TickBlock(keys, start, 1 << 20)
    got: dict[int, list] = {}
    for a, b in ((0, 100), (100, 101), (101, 450), (450, n)):
        block.fill(t, parts, a, b)
        if b in (101, n):
            pieces, newest = block.seal()
            for ch, lt, data, size in pieces:
                assert size * len(lt) == len(data)
                got.setdefault(ch, []).append((lt.copy(), bytes(data)))
    assert newest == t[-1] or keys == ("measurement",)
    assert sorted(got) == sorted(want)
    for ch, (lt, records) in want.items():
        assert np.array_equal(np.concatenate([p[0] for p in got[ch]]), lt), ch
        assert b"".join(p[1] for p in got[ch]) == records, ch


@pytest.mark.parametrize("start", [0, 1_700_000_000_123_456_789])
def test_log_times_are_start_plus_the_rounded_ns(start):
    """log_time = start + round(t·1e9) (half to even, as Python's round), computed here
    with Python integers; NaN and ±inf at the session start, nothing before 0."""
    rng = np.random.default_rng(2)
    t = np.concatenate([rng.uniform(-5, 5, 50), [0.5e-9, 1.5e-9, -2.5e-9, 1e-3 * 7],
                        [np.nan, np.inf, -np.inf, -1e10]])
    want = [start if not np.isfinite(v) else max(0, start + round(float(v) * 1e9)) for v in t]
    assert log_times(start, t).tolist() == want
    assert log_times(start, t[:54]).tolist() == want[:54]  # all finite


def test_tick_block_refuses_what_the_ring_refuses():
    with pytest.raises(ValueError, match="non-empty subset"):
        TickBlock(("can",), 0, 1 << 16)
    block = TickBlock(("controller",), 0, 1 << 16)
    with pytest.raises(ValueError, match="controller: 3 values per tick, not its 4"):
        block.fill(np.zeros(2), {"controller": (np.zeros((2, 3)),)}, 0, 2)
    with pytest.raises(ValueError, match="a column of 3 rows, not 2"):
        block.fill(np.zeros(2), {"controller": (np.zeros((3, 4)),)}, 0, 2)
    assert block.rows == 0  # nothing half-filled counts


def test_tick_rows_of_a_step_topic_go_through_the_ring(tmp_path):
    """A tick topic stored as steps (the disturbance) in tick rows: the inline writer
    takes them through the ring's tick records, so its steps are what the writer process
    stores."""
    t = np.arange(600) * 1e-3
    f = np.where((t >= 0.2) & (t < 0.25), 3.0, 0.0)
    cols = {"controller": (t, t, t, np.zeros(600)), "disturbance": (f, np.zeros(600))}
    out = {}
    for writer in ("process", "inline"):
        rec = Recorder.create(tmp_path / writer, scenario="steps", writer=writer)
        for a in range(0, 600, 100):
            rec.tick_rows(("controller", "disturbance"), t[a:a + 100],
                          {k: tuple(c[a:a + 100] for c in v) for k, v in cols.items()})
        out[writer] = _decoded(rec.close())
    # every recorded value kept, the held one inserted before each of the 2 changes
    assert len(out["inline"]["messages"]["/disturbance"]) == 602
    assert out["inline"]["messages"] == out["process"]["messages"]
    assert out["inline"]["statistics"] == out["process"]["statistics"]


def test_inline_writer_is_for_the_virtual_clock_only(tmp_path):
    for kw in ({"clock": "wall"}, {"clock": "virtual", "on_full": "drop"}):
        with pytest.raises(RecorderError, match="virtual clock only"):
            Recorder.create(tmp_path, writer="inline", **kw)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("per_call", [100, 3000])
def test_inline_writer_keeps_the_lag_bound_on_disk(tmp_path, per_call):
    """What is not yet in the .part is never more than 0.5 s of session (the bound a
    SIGKILL may lose), whether ticks come 100 a call (the native loop with a progress
    bar), 3 s of them in one call (without), or one record at a time."""
    rec = Recorder.create(tmp_path, scenario="lag", writer="inline")
    n = 3000
    t, parts = _columns(n, np.random.default_rng(5))
    part = rec.part_path
    for a in range(0, n, per_call):
        b = a + per_call
        rec.tick_rows(TICK_KEYS, t[a:b], {k: tuple(c[a:b] for c in v)
                                          for k, v in parts.items()})
        rec.controller(t[b - 1], 0.0, 0.0, 0.0, 0)
        saved = open_session(part).topics["/plant/state"].count  # messages on disk
        assert t[b - 1] - (t[saved - 1] if saved else 0.0) <= 0.5
    path = rec.close()
    s = open_session(path)
    assert np.array_equal(s.topic("plant")["t"], t)
    assert len(s.topic("controller")) == n + n // per_call


@pytest.mark.parametrize(("ts", "per_call"), [(1e-3, 100), (2e-3, 100), (1e-3, 1)])
def test_a_kill_while_ticks_are_written_loses_less_than_half_a_second(
        tmp_path, monkeypatch, ts, per_call):
    """At every chunk write — the moment a SIGKILL loses most: the call's ticks are handed
    over, its chunk not yet on disk — what is off disk spans < 0.5 s of session past the
    last chunk written (a chunk, 0.25 s, and the call), for calls of 100 ticks at 1 and
    2 ms (0.1 and 0.2 s) and of one tick; no chunk spans more than 0.25 s."""
    handed = [0.0]
    off_disk: list[float] = []
    real = SessionWriter._write_chunk

    def write_chunk(self: SessionWriter) -> None:
        off_disk.append(handed[0] - self.persisted_t)
        real(self)

    monkeypatch.setattr(SessionWriter, "_write_chunk", write_chunk)
    rec = Recorder.create(tmp_path, scenario="kill", writer="inline")
    n = 3000
    t0, parts = _columns(n, np.random.default_rng(11))
    t = t0 * (ts / 1e-3)
    parts["measurement"] = (t, *parts["measurement"][1:])
    for a in range(0, n, per_call):
        b = min(n, a + per_call)
        handed[0] = float(t[b - 1])
        rec.tick_rows(TICK_KEYS, t[a:b], {k: tuple(c[a:b] for c in v)
                                          for k, v in parts.items()})
    path = rec.close()
    assert len(off_disk) > 5 and max(off_disk) < 0.5, max(off_disk)
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    spans = [(c.message_end_time - c.message_start_time) / 1e9
             for c in summary.chunk_indexes]
    assert max(spans) <= SESSION_CHUNK_S + 1e-9
    assert np.array_equal(open_session(path).topic("plant")["t"], t)


def test_an_interrupt_waits_until_the_chunk_is_written(tmp_path, monkeypatch):
    """Ctrl-C arriving while a chunk is being written is raised once it is complete, even
    with another thread in the process that takes the signal (as OpenBLAS's do: masking
    it in the writing thread alone let it through mid-write); the session then closes
    'interrupted' with every tick handed over before, CRCs valid."""
    import threading

    real = SessionWriter._write_chunk
    sent: list[int] = []
    written: list[int] = []
    bystander_stop = threading.Event()
    bystander = threading.Thread(target=bystander_stop.wait, daemon=True)
    bystander.start()  # the signal is not blocked in it

    def write_chunk(self: SessionWriter) -> None:
        first = not sent
        if first:
            sent.append(1)
            os.kill(os.getpid(), signal.SIGINT)  # arrives in the middle of the write
        real(self)
        if first:
            written.append(1)  # not reached if the interrupt cut the write short

    monkeypatch.setattr(SessionWriter, "_write_chunk", write_chunk)
    rec = Recorder.create(tmp_path, scenario="ctrl-c", writer="inline")
    t, parts = _columns(1000, np.random.default_rng(9))
    done = 0
    try:
        with pytest.raises(KeyboardInterrupt) as info:
            for a in range(0, 1000, 100):
                rec.tick_rows(TICK_KEYS, t[a:a + 100], {k: tuple(c[a:a + 100] for c in v)
                                                        for k, v in parts.items()})
                done = a + 100
    finally:
        bystander_stop.set()
        bystander.join()
    assert sent and written and done < 1000
    path = rec.abort(info.value)
    assert path is not None
    s = open_session(path)
    assert s.complete and s.status == "interrupted"
    got = s.topic("plant")["t"]
    assert len(got) >= done and np.array_equal(got, t[:len(got)])
    with open(path, "rb") as fh:
        assert sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages()) > 0


def test_a_session_never_closed_is_finished_at_exit(tmp_path):
    """As the writer process finishes a session whose recording process ended without
    close(), the inline writer finishes it at interpreter exit: status 'aborted', every
    tick recorded."""
    import subprocess
    import sys

    from helpers.cli import cli_env

    child = ("import sys, numpy as np\n"
             "from pendhil.log import Recorder\n"
             "rec = Recorder.create(sys.argv[1], scenario='left', writer='inline')\n"
             "t = np.arange(1000) * 1e-3\n"
             "rec.tick_rows(('controller',), t, {'controller': (t, t, t, np.zeros(1000))})\n"
             "rec.event(0.5, 'info', 'x', 'y')\n")
    subprocess.run([sys.executable, "-c", child, str(tmp_path)], check=True, env=cli_env(),
                   timeout=60)
    (path,) = tmp_path.glob("*.mcap")
    assert not list(tmp_path.glob("*.part"))
    s = open_session(path)
    assert s.complete and s.status == "aborted"
    assert "without close()" in s.end["counts"]["reason"]
    assert len(s.topic("controller")) == 1000 and len(s.events()) == 1


def test_the_signal_handlers_are_back_after_the_session(tmp_path):
    """The inline writer stands in for the Ctrl-C and SIGTERM handlers while a session
    writes (to hold them back during a chunk's write) and puts back what was there."""
    before = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    rec = Recorder.create(tmp_path, scenario="handlers", writer="inline")
    t, parts = _columns(1000, np.random.default_rng(3))
    rec.tick_rows(TICK_KEYS, t, parts)  # chunks written: the handlers stood in
    during = signal.getsignal(signal.SIGINT)
    rec.close()
    assert during is not before[0]
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
