"""The writer in the recording thread itself: the fast path of a virtual-clock session.

A co-simulation has no deadline to miss, so nothing is gained by handing its records to a
writer process (:class:`~pendhil.log.record.host.ProcessHost`) — and a lot is spent:
starting that interpreter and its imports, the shared memory and its resource tracker,
the producer's 0.2 ms sleeps while the writer catches up, and the writer's own polling
(see ``benchmarks/log_cost.py --sim``). :class:`InlineHost` keeps the same records, the
same ring layout and the same :class:`~pendhil.log.record.writer.SessionWriter`, so the
file is the one the process writer writes (same topics, schemas, channels, metadata,
attachments, summary, statistics, chunk indexes, end record), but it drains the ring
*synchronously*: when a record finds the ring full or more than ``max_lag`` (0.5 s) of
session time past what is on disk, :class:`InlineProducer` writes everything recorded so
far into the ``.part`` (one zstd chunk per 0.25 s of session) before it records. The
bulk path, :meth:`Recorder.tick_rows <pendhil.log.Recorder.tick_rows>` (the native loop),
skips the ring: its columns are written straight into the open chunk's message records
(:class:`~pendhil.log.record.tickblock.TickBlock`, byte for byte the messages the ring's
tick records give), and each chunk they complete is written at once (by the chunk writer
thread where it can be had, :mod:`.chunkthread`). So a SIGKILL loses about ``max_lag`` of
session time at most — the chunk being handed over and the one in flight, 0.25 s and the
tick that closes it each (measured: ``benchmarks/crash_loss.py --mode sim``, max 0.502 s)
—, and a write failure (disk full, read-only)
raises :class:`~pendhil.log.errors.SessionWriteError` at the next record, the file closed
with what was saved. A session never closed is finished as ``aborted`` at interpreter exit.

Ctrl-C and SIGTERM are held back (their handlers deferred) while a chunk is being written, so
an interrupt never leaves a chunk half-written: it is raised right after, and the
recorder closes the session as ``interrupted`` as before.

Only for the virtual clock (:class:`~pendhil.log.Recorder` refuses it with
``clock="wall"``): a real-time loop would stall for the milliseconds a chunk takes.
"""

from __future__ import annotations

import atexit
import signal
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..topics import RECORDED
from .config import WriterConfig, WriterReport
from .consumer import Consumer
from .ring import MAX_LAG_S, Producer, ring_size
from .tickblock import check_tick_keys
from .writer import SessionWriter

#: ring slots of the inline writer: what a record waits behind at most before the ring is
#: drained (a co-simulation at 1 kHz reaches the 0.5 s lag bound after ~500 slots first;
#: 256 KiB: zeroing the 1 MiB of 4096 slots took 0.3 ms of every session's start)
INLINE_NSLOTS = 1 << 10

#: the zstd level of the inline writer's chunks: it compresses in the recording thread,
#: where level 1 (the writer process's) took 4.2 ms of the default scenario's ~0.2 s and
#: −3 takes 2.4 ms, for chunks 9 % larger (:func:`~pendhil.log.mcap.records.zstd_compressor`)
INLINE_ZSTD_LEVEL = -3

#: the tick topics stored as steps: their tick rows go through the ring (:mod:`.steps`)
_STEP_KEYS = frozenset(spec.key for spec in RECORDED if spec.steps)

_SIGNALS = {signal.SIGINT, signal.SIGTERM}


class _SignalGate:
    """Ctrl-C and SIGTERM held back while a chunk is written, then handed to the handlers
    they would have reached (see :meth:`held`).

    It stands in for those handlers from the first hold on (installed then, in the main
    thread, over whatever the recorder and the program set up by then) until
    :meth:`remove`; a handler set meanwhile by someone else replaces it and is left alone.
    Not the signals masked: Python runs a handler in the main thread whichever thread the
    signal reached, so ``pthread_sigmask`` in the writing thread alone let a
    KeyboardInterrupt through as soon as any other thread (OpenBLAS's) took the signal —
    in the middle of a chunk's write. Not the handlers swapped at every hold either: that
    took ~1.2 ms of a default co-simulation's recording (34 chunks)."""

    def __init__(self) -> None:
        self.holding = False
        self._caught: list[int] = []
        self._saved: dict[int, Any] = {}
        self._handler = self._on_signal  # one bound method: what is installed
        self._state = "new"  # "new", "on" (installed), "off" (cannot or removed)

    def _on_signal(self, signum: int, frame: Any) -> None:
        if self.holding:
            self._caught.append(signum)
        else:
            self._forward(signum, frame)

    def _forward(self, signum: int, frame: Any) -> None:
        """What the signal would have done without the gate."""
        prev = self._saved.get(signum, signal.SIG_DFL)
        if callable(prev):
            prev(signum, frame)
        elif prev == signal.SIG_DFL:  # the default action (SIGTERM: the process ends)
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)

    def _install(self) -> bool:
        if self._state == "new":
            self._state = "off"
            if threading.current_thread() is not threading.main_thread():
                return False  # no handler can interrupt this thread
            saved: dict[int, Any] = {int(s): signal.getsignal(s) for s in _SIGNALS}
            if any(h is None for h in saved.values()):  # pragma: no cover - set from C
                return False
            self._saved = saved
            for s in _SIGNALS:
                signal.signal(s, self._handler)
            self._state = "on"
        return self._state == "on"

    @contextmanager
    def held(self, lock: threading.RLock) -> Iterator[None]:
        """``lock`` held (one thread writes at a time), and Ctrl-C and SIGTERM waiting
        until the block is done (then they reach their handlers)."""
        with lock:
            if not self._install() or self.holding:
                yield
                return
            self.holding = True
            try:
                yield
            finally:
                self.holding = False
                caught, self._caught = self._caught, []
                for n in caught:
                    self._forward(n, None)

    def remove(self) -> None:
        """The handlers back as they were (where the gate still stands in for them)."""
        if self._state == "on" and threading.current_thread() is threading.main_thread():
            for s, prev in self._saved.items():
                if signal.getsignal(s) == self._handler:
                    signal.signal(s, prev)
        self._state = "off"


class InlineProducer(Producer):
    """The ring's writing end in wait mode whose wait is the writing itself: a record that
    finds no room (ring full, or past the session-time lag bound) first has the host drain
    the ring into the file, then records."""

    def __init__(self, buf: Any, nslots: int, host: InlineHost,
                 on_writer_failed: Callable[[int], None], max_lag: float = MAX_LAG_S) -> None:
        super().__init__(buf, nslots, wait=True, max_lag=max_lag,
                         on_writer_failed=on_writer_failed)
        self._serve = host.serve
        self._take = host.take

    def tick_rows(self, keys: tuple[str, ...], t: np.ndarray,
                  parts: Mapping[str, Sequence[np.ndarray]]) -> None:
        """The ticks straight into the file's chunks as message records
        (:meth:`SessionWriter.put_ticks`, no ring slots): the messages the ring's tick
        records give, behind every record the ring holds; raises (``on_writer_failed``)
        once the file could not be written. A step topic among ``keys`` (stored as its
        steps, :mod:`.steps`) goes through the ring's tick records instead."""
        if not len(t) or self.buf is None:
            return
        if _STEP_KEYS.intersection(keys):
            super().tick_rows(keys, t, parts)
            return
        self._take(keys, t, parts)
        self._refresh(None)  # what is on disk now (a write failure raises here)

    def tick_writer(self, keys: tuple[str, ...]) -> Callable[..., None]:
        """:meth:`Producer.tick_writer`'s function (ValueError for keys it refuses, at
        once), generated on its first call: a native co-simulation asks for its loop's
        tick writers (~0.1 ms each to generate) and then records in bulk instead."""
        check_tick_keys(keys)
        fn: Callable[..., None] | None = None

        def record_tick(*args: Any) -> None:
            nonlocal fn
            if fn is None:
                fn = Producer.tick_writer(self, keys)
            fn(*args)

        return record_tick

    def room(self, n: int = 1, t: float | None = None) -> bool:
        """True once ``n`` slots are free and a record at session time ``t`` is within
        ``max_lag`` of the disk, after writing out what is recorded if needed; raises
        (``on_writer_failed``) once the file could not be written."""
        st = self.state
        if self.buf is None:  # closed
            st[1] = -1
            return False
        if self._refresh(t) and st[0] + n <= st[1]:
            return True
        # the chunks the drained records close (every 0.25 s of session) usually move the
        # disk far enough; the open one is written out only when they do not
        self._serve(False)
        if self._refresh(t) and st[0] + n <= st[1]:
            return True
        self._serve(True)
        return bool(self._refresh(t) and st[0] + n <= st[1])


class InlineHost:
    """The :class:`SessionWriter` fed from a ring in this process's memory, drained by the
    recording thread itself (see the module docstring)."""

    kind = "inline"

    def __init__(self) -> None:
        self._writer: SessionWriter | None = None
        self._consumer: Consumer | None = None
        self._report: WriterReport | None = None
        self._producer: InlineProducer | None = None
        #: one thread writes at a time (several may record: the ring takes their records)
        self._lock = threading.RLock()
        self._gate = _SignalGate()

    def start(self, cfg: WriterConfig) -> Any:
        """Write the file's head (raises SessionWriteError); the ring's buffer."""
        nslots = min(cfg.nslots, INLINE_NSLOTS)
        buf = memoryview(bytearray(ring_size(nslots)))
        self._writer = SessionWriter(cfg, zstd_level=INLINE_ZSTD_LEVEL, background=True)
        self._consumer = Consumer(buf, nslots, self._writer.on_batch, self._writer.on_long)
        # what the writer process does when its recording process ends without close()
        atexit.register(self._at_exit)
        return buf

    def _at_exit(self) -> None:
        """At interpreter exit, a session never closed is finished as ``aborted``."""
        if self._writer is not None and self._report is None and self._consumer is not None \
                and self._consumer.buf is not None:
            self._writer.close_request = {"status": "aborted", "counts": {
                "reason": "the recording process ended without close()"}}
            self.wait(0.0, self._writer.part)

    def producer(self, buf: Any, on_writer_failed: Callable[[int], None]) -> InlineProducer:
        """The producer of the ring :meth:`start` returned."""
        assert self._consumer is not None
        self._producer = InlineProducer(buf, self._consumer.nslots, self, on_writer_failed)
        return self._producer

    def take(self, keys: tuple[str, ...], t: np.ndarray,
             parts: Mapping[str, Sequence[np.ndarray]]) -> None:
        """Ticks of the tick topics ``keys`` (no step topic) into the open chunk, after
        the records waiting in the ring (each topic's messages stay in recording order);
        each chunk they complete (0.25 s of session) is written at once. Ctrl-C and
        SIGTERM wait only while a chunk is written or collected from the writer thread
        (an exception between the thread's answer and its bookkeeping would lose the
        chunk's index): a tick counts once all its fields are in (:meth:`TickBlock.fill
        <.tickblock.TickBlock.fill>`), so an interrupt between leaves no half record."""
        c, w = self._consumer, self._writer
        if c is None or w is None or c.buf is None:
            return
        with self._lock:
            if self._producer is not None and c.next < self._producer.state[0]:
                self.serve(False)  # the ring's records first
            if w.writing:
                with self._gate.held(self._lock):
                    w.keep_lag(float(t[-1]), MAX_LAG_S)  # the chunk in flight, if need be
                    if w.error is not None:  # it failed (seen now): stop here
                        self._published(c, w)
                        return
            a, n = 0, len(t)
            while a < n:
                a = w.put_ticks(keys, t, parts, a)
                if w.chunk_due:
                    with self._gate.held(self._lock):
                        w.flush()
                        self._published(c, w)

    @staticmethod
    def _published(c: Consumer, w: SessionWriter) -> None:
        """Tell the producer what is on disk (after a write failure: that it failed)."""
        c.publish(w.persisted_t, not w.pending)
        if w.error is not None:
            c.fail(w.error.errno or 1)

    def serve(self, flush: bool = True) -> None:
        """Drain every complete record into the file (which writes the chunks they
        complete), with ``flush`` also the open chunk, and tell the producer what is on
        disk (after a write failure: that it failed)."""
        c, w = self._consumer, self._writer
        if c is None or w is None or c.buf is None:
            return
        with self._gate.held(self._lock):
            p = self._producer
            while True:  # no more slots looked at than tickets were handed out
                todo = c.nslots if p is None else min(c.nslots, p.state[0] - c.next)
                if todo <= 0 or not c.drain(todo):
                    break
            if flush:
                w.flush()
                w.settle()  # everything on disk: the producer waits for this
            self._published(c, w)

    def chunk_end_t(self) -> float | None:
        """Session time (s) at which the open chunk is closed; None once finished."""
        w = self._writer
        return None if w is None or self._report is not None else w.chunk_end_t

    def alive(self) -> bool:
        """True until the file is finished."""
        return self._writer is not None and self._report is None

    def wait(self, timeout: float, part: Path) -> WriterReport:
        """Write the rest, the end record and the summary (the close record is in the
        ring); the writer's report. ``timeout`` is not needed: nothing runs elsewhere."""
        assert self._writer is not None
        if self._report is None:
            w = self._writer
            try:
                with self._gate.held(self._lock):
                    self.serve()
                    req = w.close_request or {
                        "status": "aborted", "counts": {"reason": "closed without its record"}}
                    self._report = WriterReport.from_json(w.finish(
                        req.get("status", "ok"), req.get("counts", {}),
                        int(req.get("dropped", 0))))
            finally:
                self._gate.remove()
            atexit.unregister(self._at_exit)
        return self._report

    def release(self, producer: Any = None) -> None:
        """Drop the ring (the producer's closures then drop their records); a file never
        finished (a failure before its end) is closed as it is, for ``pendhil log
        recover``."""
        if producer is not None:
            producer.buf = None
            producer.state[1] = -1
        if self._consumer is not None:
            self._consumer.close()
        if self._writer is not None and self._report is None:
            self._writer.close_stream()
        self._gate.remove()
        atexit.unregister(self._at_exit)
