"""The session recorder: one MCAP file per co-simulation or HIL run.

::

    with Recorder.create("logs", scenario="paper-fig6", metadata={...},
                         attachments={"scenario.toml": b"..."}, clock="virtual") as rec:
        ...  # closed "ok" at the end of the block, "error"/"interrupted" on an exception
    rec.plant(t, x, x_dot, theta, theta_dot, F, F_dot, p_A, p_B, F_fr)
    rec.measurement(t, x, theta, F, valid)
    rec.estimate(t, x, x_dot, theta, theta_dot, F, F_dot)
    rec.controller(t, u_req, u_applied, w, flags)
    rec.disturbance(t, F_dist, tau_dist)
    rec.can(t, can_id, data, rx, cls)
    rec.timing(t, lateness, cycle, latency, overrun)
    rec.event(t, level, name, message)
    path = rec.close(status="ok", counts={...})

    # the control loop's path: everything of one tick in ONE call (one ring slot)
    record = rec.tick_writer("plant", "measurement", "estimate", "controller")
    record(t, plant9, t_sample, x, theta, F, valid, xhat6, u_req, u_applied, w, flags)

Cost on the control thread
    Each hot-path call is one ``struct.pack_into`` into a shared-memory ring
    (:mod:`pendhil.log.record.ring`) — ~0.5 µs in a hot loop, ~1.4 µs right after the loop's
    sleep (cold caches), no lock, no system call, never blocking in real time. Most of
    that is per call, not per value, so the fixed-size topics of one control tick go
    through ONE call of a *tick writer* (:meth:`Recorder.tick_writer`): one slot, one
    ``pack_into``; the writer splits it into the same topics and messages, byte for byte
    what the per-topic methods give. :class:`pendhil.loop.ControlLoop` records that way. The MCAP
    work (record building, zstd chunks, file writes) happens in a separate writer
    *process* (:mod:`pendhil.log.record.writer`) that shares no GIL with the control loop; that is
    why a process rather than a thread: a writer thread would hold the GIL for up to the
    5 ms switch interval and stall the 1 kHz loop (``benchmarks/log_cost.py``).
    ``writer="thread"``: the same writer in a thread, where a process cannot start.

Co-simulation: ``writer="inline"``
    A virtual-clock session with no deadline (what :mod:`pendhil.cosim.master` records)
    gains nothing from a second interpreter (its start made a recorded default scenario
    cost +76 % wall time). The inline writer (:mod:`pendhil.log.record.inline`) writes
    the same file from the recording thread; :meth:`tick_rows` goes straight into the
    chunks (:meth:`next_chunk_t`: where the open one ends). Virtual clock only.

Time
    ``t`` is seconds on the session clock: simulated time with ``clock="virtual"``, wall
    time since :meth:`Recorder.create` with ``clock="wall"`` (:meth:`now`). Each message
    stores ``t`` and log_time = start_ns + round(t·1e9) (:mod:`pendhil.log.topics`).
    ``t`` must be finite.

Metadata
    ``metadata`` values that are dicts become MCAP metadata records of that name (e.g.
    ``"plant"``: the PendulumParams fields, ``"gains"``: Kp, KI at full precision and the
    requested poles); other values go into the ``session`` record with pendhil's version,
    git revision, scenario, clock, start time. Strings are stored verbatim, everything else
    as JSON (floats at full precision). The end record ``end`` holds status, counts, the
    message counts per topic and the number of records dropped.

Crash safety
    See :mod:`pendhil.log.record.writer`: ``NAME.mcap.part`` flushed every ``flush_interval``
    (0.5 s) and every 0.25 s of session time, renamed at close; with the virtual clock a
    record waits while it is more than 0.5 s of session past what is on disk
    (:mod:`pendhil.log.record.ring`; the inline writer writes out what is recorded before
    such a record), so a SIGKILL of the recording process and its writer loses ≤ 0.5 s of
    session time however fast the co-simulation runs. ``pendhil log recover``
    and :func:`pendhil.log.open_session` read a ``.part``. Names are
    ``YYYYmmdd-HHMMSS-<scenario>[-n].mcap`` (:mod:`pendhil.log.naming`) and never
    overwrite an existing file.

Failures
    A session file that cannot be written (read-only directory, disk full, I/O error) is a
    :class:`SessionWriteError` naming the file and the errno: at :meth:`Recorder.create`
    (nothing is left behind), at the next record with the virtual clock, at
    :meth:`Recorder.close` with the wall clock (a real-time loop is never stopped by its
    log); the file is then closed with what was saved (status ``error``) when there is
    room for its end, else cut back to its last complete chunk. SIGTERM ends a recording
    like Ctrl-C (:class:`SessionTerminated`, a ``KeyboardInterrupt``, in the main thread
    while a recorder created there is open); :meth:`abort` saves it as ``interrupted``.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import RecorderError, SessionTerminated, SessionWriteError
from ..naming import os_error_text, reserve_path
from ..topics import LOG_LEVELS, RECORDED, TOPIC_BY_KEY
from .config import Clock, OnFull, WriterConfig, WriterKind, check_options
from .events import for_people, source_name
from .inline import InlineHost
from .metadata import attachment_records, check_metadata_keys, metadata_records
from .methods import METHOD_PARAMS, VALUES, FirstCall, TopicMethods
from .ring import DEFAULT_NSLOTS, LONG_CLOSE, LONG_EVENT, Producer
from .sigterm import SigtermAsInterrupt

if TYPE_CHECKING:
    from .config import WriterReport
    from .host import ProcessHost, ThreadHost

log = logging.getLogger(__name__)


def _new_host(writer: str) -> ProcessHost | ThreadHost | InlineHost:
    """The writer host of kind ``writer``; the process and thread hosts are imported
    only for a session that uses them (a co-simulation writes inline)."""
    if writer == "inline":
        return InlineHost()
    from .host import ProcessHost, ThreadHost

    return ProcessHost() if writer == "process" else ThreadHost()


def _noop(*_args: Any) -> None:
    return None


class Recorder(TopicMethods):
    """Records one session; build it with :meth:`create`. Thread-safe hot path; a context
    manager (closes ``ok``, or :meth:`abort` with the exception that ended the block)."""

    def __init__(self, part: Path, *, scenario: str, metadata: Mapping[str, Any],
                 attachments: Mapping[str, bytes | str], clock: Clock, writer: WriterKind,
                 flush_interval: float, fsync: bool, nslots: int,
                 on_full: OnFull | None = None, can_log: str = "") -> None:
        check_options(clock, writer, on_full)
        self.part_path = part
        self.path: Path | None = None
        self.scenario = scenario
        self.clock = clock
        self.start_ns = time.time_ns()
        #: the writer's report once closed (what was saved, a write failure)
        self.report: WriterReport | None = None
        self._t0 = time.monotonic()
        self._closed = False
        self._host: ProcessHost | ThreadHost | InlineHost = _new_host(writer)
        self._sigterm = SigtermAsInterrupt()
        cfg = WriterConfig(
            part_path=str(part), start_ns=self.start_ns, nslots=nslots,
            flush_interval=float(flush_interval), fsync=bool(fsync),
            metadata=metadata_records(scenario, metadata, clock, self.start_ns, writer),
            attachments=attachment_records(attachments),
            # below the real-time loop's priority; a co-simulation waits for its writer
            nice=10 if clock == "wall" else 0, can_log=can_log)
        try:
            buf = self._start(cfg)
        except BaseException:
            self._host.release()
            try:
                part.unlink()
            except OSError:
                pass
            raise
        wait = on_full == "wait" or (on_full is None and clock == "virtual")
        self._producer = self._host.producer(buf, self._writer_failed) \
            if isinstance(self._host, InlineHost) else \
            Producer(buf, nslots, wait=wait, alive=self._host.alive,
                     on_writer_failed=self._writer_failed)
        self._tick_writers: dict[tuple[str, ...], Any] = {}
        # a virtual-clock session's topic methods are generated on their first call, each
        # alone (the seven in one compile took ~0.4 ms of a session's start, and a native
        # co-simulation records in bulk: it calls one); a real-time loop's all now, in one
        # compile, so that no tick pays for one
        if clock == "wall":
            self._make_writers(tuple(spec.key for spec in RECORDED))
        else:
            for spec in RECORDED:
                setattr(self, spec.key, FirstCall(self, spec.key, self._make_writers))
        self._sigterm.install()

    def _make_writers(self, keys: tuple[str, ...]) -> None:
        """The typed topic methods ``keys`` as the ring's closures, each with its method's
        exact signature (:meth:`~pendhil.log.record.ring.Producer.writers_for`)."""
        specs = [(k, spec) for k, spec in enumerate(RECORDED) if spec.key in keys]
        fns = self._producer.writers_for([
            (k, p, VALUES.get(spec.key, p))
            for k, spec in specs for p in (", ".join(METHOD_PARAMS[spec.key]),)])
        for (_k, spec), fn in zip(specs, fns, strict=True):
            setattr(self, spec.key, fn)

    def _start(self, cfg: WriterConfig) -> Any:
        """Start the writer host; a process that cannot start falls back to a thread."""
        try:
            return self._host.start(cfg)
        except SessionWriteError:
            raise
        except (OSError, RecorderError) as exc:
            if self._host.kind != "process":
                raise
            # e.g. no usable interpreter to start: record anyway, in a thread
            log.warning("MCAP writer process unavailable (%s); writing from a thread of "
                        "this process", exc)
            self._host.release()
            session = dict(cfg.metadata["session"])
            session["writer"] = f"thread (process failed: {exc})"
            cfg = cfg.replace(metadata={**cfg.metadata, "session": session})
            self._host = _new_host("thread")
            return self._host.start(cfg)

    def _writer_failed(self, errno: int) -> None:
        """The writer could not write (virtual clock: the producer calls this and stops)."""
        self._sigterm.restore()
        raise SessionWriteError(
            f"cannot write {self.part_path}: "
            f"{os_error_text(OSError(errno, os.strerror(errno)))}")

    def tick_writer(self, *keys: str) -> Callable[..., None]:
        """A function that records several topics of one tick in ONE call.

        ``keys``: topic keys among plant, measurement, estimate, controller, disturbance,
        timing (``can`` comes several frames a tick: :meth:`can`). The function's
        arguments are ``t`` then, in that topic order, the plant state as ONE sequence of
        its 9 values (x, x_dot, theta, theta_dot, F, F_dot, p_A, p_B, F_fr), the
        measurement's t_sample, x, theta, F, valid (its own sample time: a rig samples
        before the tick reads), the estimate as ONE sequence of 6, the controller's u_req,
        u_applied, w, flags, the disturbance's F_dist, tau_dist, the timing's lateness,
        cycle, latency, overrun — for the topics chosen. The session gets exactly the
        messages the per-topic methods would write (the measurement with ``t_sample``, the
        others with ``t``).
        Writers are cached per set of topics; after :meth:`close` they record nothing.
        """
        if self._closed:
            return _noop
        key = tuple(sorted(set(keys)))
        fn = self._tick_writers.get(key)
        if fn is None:
            try:
                fn = self._producer.tick_writer(key)
            except ValueError as exc:
                raise RecorderError(str(exc)) from None
            self._tick_writers[key] = fn
        return fn

    def tick_rows(self, keys: Sequence[str], t: NDArray[np.float64],
                  parts: Mapping[str, Sequence[NDArray[Any]]]) -> None:
        """Record ``len(t)`` ticks of the topics ``keys`` at once from arrays: exactly the
        records ``len(t)`` calls of :meth:`tick_writer`'s function would give (the same
        ring slots, byte for byte), at a fraction of their cost — the bulk path of a loop
        that keeps its ticks in arrays (:mod:`pendhil.cosim.native`).

        ``t``: the tick times (s); ``parts[key]``: the topic's values after ``t`` as
        columns of ``len(t)`` rows in field order (the measurement's own sample time
        first), a 2-D column standing for that many fields (the plant's 9 outputs, the
        estimate's 6). After :meth:`close` it records nothing.
        """
        if self._closed:
            return
        try:
            self._producer.tick_rows(tuple(keys), np.asarray(t, dtype=np.float64), parts)
        except (ValueError, KeyError) as exc:
            raise RecorderError(f"tick_rows: {exc}") from None

    def next_chunk_t(self) -> float | None:
        """Session time (s) at which the writer closes its open chunk, for a loop that
        hands its ticks over in bulk (:meth:`tick_rows`): ticks up to the first at or past
        it go into that chunk in one piece. None where chunks follow the wall clock (the
        writer process and thread) or the session is closed."""
        host = self._host
        return None if self._closed or not isinstance(host, InlineHost) else \
            host.chunk_end_t()

    # ------------------------------------------------------------------ construction
    @classmethod
    def create(cls, out_dir: str | os.PathLike[str] | None = None, *, scenario: str = "session",
               metadata: Mapping[str, Any] | None = None,
               attachments: Mapping[str, bytes | str] | None = None, clock: Clock = "virtual",
               writer: WriterKind = "process", flush_interval: float = 0.5,
               fsync: bool = False, nslots: int = DEFAULT_NSLOTS,
               on_full: OnFull | None = None,
               can_log: str | os.PathLike[str] | None = None) -> Recorder:
        """Start recording a new session into ``out_dir`` (default ``./logs``).

        Returns once the writer has written the header, metadata, attachments and schemas
        (so a failure to write shows here: :class:`SessionWriteError` naming the path and
        errno, and nothing is left in ``out_dir``). ``flush_interval`` (s of wall time)
        bounds what a crash can lose in real time; ``fsync`` also forces each flush to the
        disk. ``on_full`` says what a record does when the writer is behind: ``"drop"``
        (counted in :attr:`dropped`; the default with the wall clock, where the control
        thread must never block) or ``"wait"`` (the default with the virtual clock: the
        co-simulation waits rather than losing data or running > 0.5 s of session ahead
        of the disk). ``can_log``: also write every CAN frame, live, to this file in the
        format of its suffix (:mod:`pendhil.log.export.canlog`).
        """
        check_options(clock, writer, on_full)
        check_metadata_keys(metadata or {})
        d = Path("logs") if out_dir is None else Path(out_dir)
        if not 0.01 <= flush_interval <= 1.0:
            raise RecorderError("flush_interval must be between 0.01 and 1 s "
                                "(a crash may lose up to that much)")
        try:
            d.mkdir(parents=True, exist_ok=True)
            part = reserve_path(d, scenario)
        except OSError as exc:
            where = exc.filename or d
            raise SessionWriteError(f"cannot create a session file in {d}: "
                                    f"{os_error_text(exc)}: {where}") from None
        rec = cls(part, scenario=scenario, metadata=metadata or {},
                  attachments=attachments or {}, clock=clock, writer=writer,
                  flush_interval=flush_interval, fsync=fsync, nslots=nslots,
                  on_full=on_full, can_log=str(can_log) if can_log else "")
        log.debug("recording %s (clock %s, writer %s, %d ring slots, flush every %g s%s)",
                  part, clock, writer, nslots, flush_interval,
                  f", CAN log {can_log}" if can_log else "")
        return rec

    # ------------------------------------------------------------------ recording
    def now(self) -> float:
        """Seconds since the session started on the wall (monotonic) clock."""
        return time.monotonic() - self._t0

    @property
    def dropped(self) -> int:
        """Records dropped because the ring was full (the writer fell ~8 s behind)."""
        return int(self._producer.state[2])

    def event(self, t: float, level: str, name: str, message: str, *,
              file: str | None = None, line: int | None = None) -> None:
        """A text event (fault, safety action, disturbance…) as a ``foxglove.Log`` message.

        ``level`` is "debug", "info", "warning", "error" or "fatal"; ``name`` says who
        (e.g. ``safety.stale``). ``file``/``line`` default to the caller's source line
        (path from the ``pendhil`` package on). Numbers written with float noise in
        ``message`` (``1.5030000000000001``) are rounded for people to 6 significant
        digits (``1.503``). Costs a few µs (JSON): meant for events, not every tick.
        """
        if self._closed:
            return
        if level not in LOG_LEVELS:
            raise RecorderError(f"event level must be one of {sorted(LOG_LEVELS)}, "
                                f"not {level!r}")
        if not math.isfinite(t):
            t = self.now() if self.clock == "wall" else 0.0
        if file is None:
            caller = sys._getframe(1)
            file, line = source_name(caller.f_code.co_filename), caller.f_lineno
        data = json.dumps({"t": float(t), "level": level, "name": str(name),
                           "message": for_people(str(message)), "file": str(file),
                           "line": max(0, int(line or 0))}).encode()
        self._producer.long(LONG_EVENT, data)

    # ------------------------------------------------------------------ closing
    def close(self, status: str = "ok", counts: Mapping[str, Any] | None = None,
              timeout: float = 60.0) -> Path:
        """Finish the session: end record, summary, rename ``.part`` → ``.mcap``.

        Waits for the writer to drain everything recorded. Returns the final path (the same
        on a second call). Recording calls after close are ignored. Raises
        :class:`SessionWriteError` if the file could not be written (its message says
        what was saved, and where: the ``.mcap`` closed with status ``error``, or the
        ``.part`` cut to its last complete chunk).
        """
        if self._closed:
            if self.path is None:
                raise RecorderError("the session was not closed cleanly; see "
                                    f"{self.part_path}")
            return self.path
        self._closed = True
        self._sigterm.restore()
        for spec in RECORDED:
            setattr(self, spec.key, _noop)
        holes = self._producer.repair()  # records an exception cut in half
        if holes:
            log.info("%d record(s) interrupted half-way were skipped", holes)
        req = {"status": str(status), "counts": dict(counts or {}),
               "dropped": self._producer.state[2]}
        data = json.dumps(req, default=str).encode()
        while not self._producer.long(LONG_CLOSE, data):
            if not self._host.alive():
                break
            time.sleep(0.01)
        try:
            self.report = self._host.wait(timeout, self.part_path)
        finally:
            self._host.release(self._producer)
        if self.report.complete:
            self.path = self.report.path
        if self.report.error:
            raise SessionWriteError(f"{self.report.error}; saved {self.report.saved()}"
                                    + ("" if self.report.complete else
                                       " (pendhil log recover, on a disk with room)"))
        assert self.path is not None
        return self.path

    def abort(self, exc: BaseException) -> Path | None:
        """Close a session that an exception ended early, keeping all that was recorded.

        Status ``"interrupted"`` for Ctrl-C and SIGTERM (KeyboardInterrupt), else
        ``"error"``; the reason goes into an ``/events`` message and the end record's
        counts. What was saved and where is added to ``exc`` as a note (the CLI prints it
        with its error line). Never raises. Returns the final path, or None when the
        session could not be closed (the ``.part`` remains for ``pendhil log recover``).
        """
        if self._closed:
            return self.path
        interrupted = isinstance(exc, KeyboardInterrupt)
        status = "interrupted" if interrupted else "error"
        if isinstance(exc, SessionTerminated):
            reason = "terminated by SIGTERM"
        elif interrupted:
            reason = "interrupted by Ctrl-C (KeyboardInterrupt)"
        else:
            reason = f"{type(exc).__name__}: {exc}"
        try:
            # NaN: now on the wall clock, the session start on the virtual one
            self.event(math.nan, "error", "recorder", f"session ended early: {reason}",
                       file="", line=0)
            path = self.close(status, {"reason": reason})
        except SessionWriteError as err:
            rep = self.report
            if rep is not None and rep.complete:
                exc.add_note(f"pendhil: session saved (error): {rep.saved()}")
            elif rep is not None:
                exc.add_note(f"pendhil: the session could not be closed; saved "
                             f"{rep.saved()} (pendhil log recover, on a disk with room)")
            else:
                exc.add_note(f"pendhil: {err}")
            return self.path
        except Exception as err:  # noqa: BLE001 - the original exception must win
            exc.add_note(f"pendhil: the session could not be closed ({err}); its data is "
                         f"in {self.part_path} (pendhil log recover)")
            return None
        saved = self.report.saved() if self.report is not None else str(path)
        exc.add_note(f"pendhil: session saved ({status}): {saved}")
        return path

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if not self._closed:
            self.close("ok") if exc is None else self.abort(exc)

    def __repr__(self) -> str:
        return f"Recorder({self.path or self.part_path}, scenario={self.scenario!r})"


__all__ = ["METHOD_PARAMS", "Recorder", "RecorderError", "SessionTerminated", "SessionWriteError",
           "TOPIC_BY_KEY", "reserve_path"]
