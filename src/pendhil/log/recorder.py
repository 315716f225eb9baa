"""The session recorder: one MCAP file per co-simulation or HIL run (interfaces.md §3).

::

    rec = Recorder.create("logs", scenario="paper-fig6", metadata={...},
                          attachments={"scenario.toml": b"..."}, clock="virtual")
    rec.plant(t, x, x_dot, theta, theta_dot, F, F_dot, p_A, p_B, F_fr)
    rec.measurement(t, x, theta, F, valid)
    rec.estimate(t, x1, x2, x3, x4, x5, x6)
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
    (:mod:`pendhil.log.ring`) — ~0.5 µs in a hot loop, ~1.4 µs right after the loop's
    sleep (cold caches), no lock, no system call, never blocking in real time. Most of
    that is per call, not per value, so the fixed-size topics of one control tick go
    through ONE call of a *tick writer* (:meth:`Recorder.tick_writer`): one slot, one
    ``pack_into``; the writer splits it into the same topics and messages, byte for byte
    what the per-topic methods give. :class:`pendhil.loop.ControlLoop` records that way. The MCAP
    work (record building, zstd chunks, file writes) happens in a separate writer
    *process* (:mod:`pendhil.log.writer`) that shares no GIL with the control loop; that is
    why a process rather than a thread: a writer thread would hold the GIL for up to the
    5 ms switch interval and stall the 1 kHz loop. ``benchmarks/log_cost.py`` measures it.
    ``writer="thread"`` runs the same writer in a thread of this process (no process start,
    but GIL stalls), e.g. where starting a process is not possible.

Time
    ``t`` is seconds on the session clock: simulated time with ``clock="virtual"``, wall
    time since :meth:`Recorder.create` with ``clock="wall"`` (:meth:`now` gives it). Each
    message stores ``t`` and log_time = start_ns + round(t·1e9) (see
    :mod:`pendhil.log.schemas`). ``t`` must be finite.

Metadata
    ``metadata`` values that are dicts become MCAP metadata records of that name (e.g.
    ``"plant"``: the PendulumParams fields, ``"gains"``: Kp, KI at full precision and the
    requested poles); other values go into the ``session`` record with pendhil's version,
    git revision, scenario, clock, start time. Strings are stored verbatim, everything else
    as JSON (floats at full precision). The end record ``end`` holds status, counts, the
    message counts per topic and the number of records dropped.

Crash safety
    See :mod:`pendhil.log.writer`: ``NAME.mcap.part`` flushed every ``flush_interval``
    (0.5 s), renamed at close; a killed session loses ≤ ~0.5 s, ``pendhil log recover``
    and :func:`pendhil.log.open_session` read a ``.part``. Names are
    ``YYYYmmdd-HHMMSS-<scenario>[-n].mcap`` and never overwrite an existing file.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import platform
import re
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

from .. import __version__
from ..errors import PendhilError
from ..jsonout import dumps
from .ring import DEFAULT_NSLOTS, LONG_CLOSE, LONG_EVENT, Consumer, Producer, ring_size
from .schemas import LOG_LEVELS, TOPIC_BY_KEY, TOPICS

_MEDIA = {".toml": "application/toml", ".json": "application/json", ".txt": "text/plain",
          ".dbc": "text/plain", ".yaml": "application/yaml", ".yml": "application/yaml",
          ".csv": "text/csv", ".png": "image/png"}
RESERVED_RECORDS = ("end",)


class RecorderError(PendhilError):
    """The recorder could not start, or was used wrongly (bad arguments, after close)."""


def git_revision(where: str | os.PathLike[str] | None = None) -> str:
    """The git revision of pendhil's source tree ("" when not a git checkout), with
    ``-dirty`` appended when files under the package directory (``where``, default the
    installed ``pendhil`` package) differ from that commit (``git status --porcelain``)."""
    here = Path(where) if where is not None else Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=2.0)
        if out.returncode != 0:
            return ""
        rev = out.stdout.strip()
        st = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                             "."], cwd=here, capture_output=True, text=True, timeout=5.0)
    except (OSError, subprocess.SubprocessError):
        return ""
    if st.returncode == 0 and st.stdout.strip():
        rev += "-dirty"
    return rev


def _stringify(value: Any) -> str:
    return value if isinstance(value, str) else dumps(value, indent=None)


def _safe_scenario(scenario: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_.-]+", "_", scenario).strip("._") or "session"
    return s[:80]


def reserve_path(out_dir: Path, scenario: str, when: float | None = None) -> Path:
    """Create (exclusively) and return a fresh ``…/YYYYmmdd-HHMMSS-<scenario>[-n].mcap.part``.

    Neither the ``.part`` nor the final ``.mcap`` of the chosen name exists yet.
    """
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    stem = f"{stamp}-{_safe_scenario(scenario)}"
    n = 0
    while True:
        name = stem if n == 0 else f"{stem}-{n}"
        final = out_dir / f"{name}.mcap"
        part = out_dir / f"{name}.mcap.part"
        if not final.exists():
            try:
                fd = os.open(part, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                pass
            else:
                os.close(fd)
                return part
        n += 1


def _noop(*_args: Any) -> None:
    return None


class Recorder:
    """Records one session; build it with :meth:`create`. Thread-safe hot path."""

    # hot-path methods are replaced per instance by generated closures (see __init__); the
    # definitions below document the signatures and are what runs after close (no-ops).

    def plant(self, t: float, x: float, x_dot: float, theta: float, theta_dot: float,
              F: float, F_dot: float, p_A: float, p_B: float, F_fr: float) -> None:
        """True plant state (SI; pressures in Pa, F_fr the friction force)."""

    def measurement(self, t: float, x: float, theta: float, F: float, valid: bool) -> None:
        """Measured outputs y = [x, θ, F] (eq. 25); valid False for stale/rejected data."""

    def estimate(self, t: float, x1: float, x2: float, x3: float, x4: float, x5: float,
                 x6: float) -> None:
        """State estimate x̂ in the order of eq. (22)."""

    def controller(self, t: float, u_req: float, u_applied: float, w: float,
                   flags: int) -> None:
        """Requested and applied u (V), integrator w (V), flags (pendhil.loop.FLAG_*)."""

    def disturbance(self, t: float, F_dist: float, tau_dist: float) -> None:
        """External disturbance force (N) and torque (N·m)."""

    def can(self, t: float, can_id: int, data: bytes, rx: bool, cls: int) -> None:
        """A raw classic CAN frame (≤ 8 data bytes); rx True = received; cls its class."""

    def timing(self, t: float, lateness: float, cycle: float, latency: float,
               overrun: bool) -> None:
        """Loop timing in seconds; overrun True when the tick missed its deadline."""

    def __init__(self, part: Path, *, scenario: str, metadata: Mapping[str, Any],
                 attachments: Mapping[str, bytes | str], clock: str, writer: str,
                 flush_interval: float, fsync: bool, nslots: int,
                 on_full: str | None = None) -> None:
        if clock not in ("virtual", "wall"):
            raise RecorderError(f"clock must be 'virtual' or 'wall', not {clock!r}")
        if writer not in ("process", "thread"):
            raise RecorderError(f"writer must be 'process' or 'thread', not {writer!r}")
        self.part_path = part
        self.path: Path | None = None
        self.scenario = scenario
        self.clock = clock
        self.start_ns = time.time_ns()
        self._t0 = time.monotonic()
        self._closed = False
        self._proc: subprocess.Popen[bytes] | None = None
        self._thread: threading.Thread | None = None
        self._shm: Any = None
        self._shm_named = True
        try:
            cfg: dict[str, Any] = {
                "part_path": str(part), "start_ns": self.start_ns, "nslots": nslots,
                "flush_interval": float(flush_interval), "fsync": bool(fsync),
                "metadata": self._metadata_records(scenario, metadata, clock),
                "attachments": {
                    name: (_MEDIA.get(Path(name).suffix.lower(), "application/octet-stream"),
                           data.encode() if isinstance(data, str) else bytes(data))
                    for name, data in attachments.items()},
            }
            cfg["metadata"]["session"]["writer"] = writer
            if writer == "process":
                try:
                    buf = self._start_process(cfg, nslots)
                except (OSError, RecorderError) as exc:
                    # e.g. no usable interpreter to start: record anyway, in a thread
                    print(f"pendhil: warning: MCAP writer process unavailable ({exc}); "
                          "writing from a thread of this process", file=sys.stderr)
                    self._cleanup_shm()
                    self._proc = None
                    cfg["metadata"]["session"]["writer"] = f"thread (process failed: {exc})"
                    buf = self._start_thread(cfg, nslots)
            else:
                buf = self._start_thread(cfg, nslots)
        except BaseException:
            self._cleanup_shm()
            try:
                part.unlink()
            except OSError:
                pass
            raise
        wait = on_full == "wait" or (on_full is None and clock == "virtual")
        self._producer = Producer(buf, nslots, wait=wait, alive=self._writer_alive)
        self._tick_writers: dict[tuple[str, ...], Any] = {}
        pr = self._producer
        for k, spec in enumerate(TOPICS):
            if spec.key == "can":
                fn = pr.writer_for(k, "t, can_id, data, rx, cls",
                                   "t, can_id, len(data), rx, cls, bytes(data)")
            else:
                fn = pr.writer_for(k)
            setattr(self, spec.key, fn)

    def tick_writer(self, *keys: str) -> Any:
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

    # ------------------------------------------------------------------ construction
    @classmethod
    def create(cls, out_dir: str | os.PathLike[str] | None = None, *, scenario: str = "session",
               metadata: Mapping[str, Any] | None = None,
               attachments: Mapping[str, bytes | str] | None = None, clock: str = "virtual",
               writer: str = "process", flush_interval: float = 0.5, fsync: bool = False,
               nslots: int = DEFAULT_NSLOTS, on_full: str | None = None) -> Recorder:
        """Start recording a new session into ``out_dir`` (default ``./logs``).

        Returns once the writer has written the header, metadata, attachments and schemas
        (so a failure to write shows here, as :class:`RecorderError`). ``flush_interval``
        bounds what a crash can lose; ``fsync`` also forces each flush to the disk.
        ``on_full`` says what a record does when the ring is full (the writer fell behind):
        ``"drop"`` (counted in :attr:`dropped`; the default with the wall clock, where the
        control thread must never block) or ``"wait"`` (the default with the virtual clock:
        a co-simulation faster than the writer waits rather than losing data).
        """
        if on_full not in (None, "drop", "wait"):
            raise RecorderError(f"on_full must be 'drop' or 'wait', not {on_full!r}")
        if clock not in ("virtual", "wall"):
            raise RecorderError(f"clock must be 'virtual' or 'wall', not {clock!r}")
        if writer not in ("process", "thread"):
            raise RecorderError(f"writer must be 'process' or 'thread', not {writer!r}")
        for key in (metadata or {}):
            if key in RESERVED_RECORDS:
                raise RecorderError(f"metadata key {key!r} is reserved for the end record")
        d = Path("logs") if out_dir is None else Path(out_dir)
        if not 0.01 <= flush_interval <= 1.0:
            raise RecorderError("flush_interval must be between 0.01 and 1 s "
                                "(a crash may lose up to that much)")
        try:
            d.mkdir(parents=True, exist_ok=True)
            part = reserve_path(d, scenario)
        except OSError as exc:
            raise RecorderError(f"cannot create a session file in {d}: {exc}") from exc
        return cls(part, scenario=scenario, metadata=metadata or {},
                   attachments=attachments or {}, clock=clock, writer=writer,
                   flush_interval=flush_interval, fsync=fsync, nslots=nslots,
                   on_full=on_full)

    @staticmethod
    def _metadata_records(scenario: str, metadata: Mapping[str, Any],
                          clock: str) -> dict[str, dict[str, str]]:
        session: dict[str, str] = {}
        records: dict[str, dict[str, str]] = {}
        for key, value in metadata.items():
            if key in RESERVED_RECORDS:
                raise RecorderError(f"metadata key {key!r} is reserved for the end record")
            if isinstance(value, Mapping):
                records[str(key)] = {str(k): _stringify(v) for k, v in value.items()}
            else:
                session[str(key)] = _stringify(value)
        start = time.time()
        session.update({
            "pendhil_version": __version__,
            "git_revision": git_revision(),
            "scenario": scenario,
            "clock": clock,
            "start_ns": str(time.time_ns()),
            "start_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(start)),
            "host": platform.node(),
            "python": platform.python_version(),
            "topics": json.dumps({s.key: s.topic for s in TOPICS}),
        })
        return {"session": session, **records}

    def _start_process(self, cfg: dict[str, Any], nslots: int) -> Any:
        from multiprocessing import shared_memory

        self._shm = shared_memory.SharedMemory(create=True, size=ring_size(nslots))
        # touch every page now: a first-touch page fault (~µs) must not hit the control thread
        self._shm.buf[:] = bytes(len(self._shm.buf))
        cfg["shm_name"] = self._shm.name
        cfg["metadata"]["session"]["start_ns"] = str(self.start_ns)
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                   else "")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "pendhil.log.writer_process"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, env=env, start_new_session=False)
        assert self._proc.stdin is not None and self._proc.stdout is not None
        try:
            self._proc.stdin.write(pickle.dumps(cfg))
            self._proc.stdin.close()
        except BrokenPipeError:
            pass
        self._proc.stdin = None  # closed: communicate() must not flush it
        line = self._proc.stdout.readline()
        if line.strip() == b"READY":
            # the writer has unlinked the name (see writer_process): not ours to clean up
            from multiprocessing import resource_tracker

            resource_tracker.unregister(self._shm._name, "shared_memory")
            self._shm_named = False
        else:
            self._proc.wait(timeout=10)
            raise RecorderError(f"the MCAP writer process failed to start writing "
                                f"{cfg['part_path']} (exit {self._proc.returncode})")
        return self._shm.buf

    def _start_thread(self, cfg: dict[str, Any], nslots: int) -> Any:
        from .writer import SessionWriter, run_consumer

        buf = memoryview(bytearray(ring_size(nslots)))
        buf[:] = bytes(len(buf))  # fault every page in now, not on the control thread
        cfg["metadata"]["session"]["start_ns"] = str(self.start_ns)
        try:
            sw = SessionWriter(cfg)
        except OSError as exc:
            raise RecorderError(f"cannot write {cfg['part_path']}: {exc}") from exc
        consumer = Consumer(buf, nslots, sw.on_batch, sw.on_long)
        self._thread_result: list[Any] = []

        def work() -> None:
            status, counts, dropped = run_consumer(
                sw, consumer, cfg["flush_interval"],
                alive=lambda: threading.main_thread().is_alive())
            self._thread_result.append(sw.finish(status, counts, dropped))

        self._thread = threading.Thread(target=work, name="pendhil-mcap-writer", daemon=True)
        self._thread.start()
        return buf

    # ------------------------------------------------------------------ recording
    def now(self) -> float:
        """Seconds since the session started on the wall (monotonic) clock."""
        return time.monotonic() - self._t0

    @property
    def dropped(self) -> int:
        """Records dropped because the ring was full (the writer fell ~8 s behind)."""
        return self._producer.state[2]

    def event(self, t: float, level: str, name: str, message: str) -> None:
        """A text event (fault, safety action, disturbance…) as a ``foxglove.Log`` message.

        ``level`` is "debug", "info", "warning", "error" or "fatal". Costs a few µs (JSON):
        meant for events, not for every tick.
        """
        if self._closed:
            return
        if level not in LOG_LEVELS:
            raise RecorderError(f"event level must be one of {sorted(LOG_LEVELS)}, "
                                f"not {level!r}")
        if not math.isfinite(t):
            t = self.now() if self.clock == "wall" else 0.0
        data = json.dumps({"t": float(t), "level": level, "name": str(name),
                           "message": str(message)}).encode()
        self._producer.long(LONG_EVENT, data)

    # ------------------------------------------------------------------ closing
    def close(self, status: str = "ok", counts: Mapping[str, Any] | None = None,
              timeout: float = 60.0) -> Path:
        """Finish the session: end record, summary, rename ``.part`` → ``.mcap``.

        Waits for the writer to drain everything recorded. Returns the final path (the same
        on a second call). Recording calls after close are ignored.
        """
        if self._closed:
            if self.path is None:
                raise RecorderError("the session was not closed cleanly; see "
                                    f"{self.part_path}")
            return self.path
        self._closed = True
        for spec in TOPICS:
            setattr(self, spec.key, _noop)
        req = {"status": str(status), "counts": dict(counts or {}),
               "dropped": self._producer.state[2]}
        data = json.dumps(req, default=str).encode()
        while not self._producer.long(LONG_CLOSE, data):
            if not self._writer_alive():
                break
            time.sleep(0.01)
        try:
            self.path = self._wait(timeout)
        finally:
            self._cleanup_shm()
        return self.path

    def abort(self, exc: BaseException) -> Path | None:
        """Close a session that an exception ended early, keeping all that was recorded.

        Status ``"interrupted"`` for Ctrl-C (KeyboardInterrupt), else ``"error"``; the
        reason goes into an ``/events`` message and the end record's counts. The saved
        path is added to ``exc`` as a note (the CLI prints it with its error line). Never
        raises: a failure to close is noted on ``exc`` instead (the ``.part`` remains for
        ``pendhil log recover``). Returns the path, or None.
        """
        if self._closed:
            return self.path
        interrupted = isinstance(exc, KeyboardInterrupt)
        status = "interrupted" if interrupted else "error"
        reason = ("interrupted by Ctrl-C (KeyboardInterrupt)" if interrupted
                  else f"{type(exc).__name__}: {exc}")
        try:
            # NaN: now on the wall clock, the session start on the virtual one
            self.event(math.nan, "error", "recorder", f"session ended early: {reason}")
            path = self.close(status, {"reason": reason})
        except Exception as err:  # noqa: BLE001 - the original exception must win
            exc.add_note(f"pendhil: the session could not be closed ({err}); its data is "
                         f"in {self.part_path} (pendhil log recover)")
            return None
        exc.add_note(f"pendhil: session saved ({status}): {path}")
        return path

    def _writer_alive(self) -> bool:
        if self._proc is not None:
            return self._proc.poll() is None
        return self._thread is not None and self._thread.is_alive()

    def _wait(self, timeout: float) -> Path:
        if self._proc is not None:
            assert self._proc.stdout is not None
            try:
                out, _ = self._proc.communicate(timeout=timeout)
            except subprocess.TimeoutExpired as exc:
                self._proc.kill()
                self._proc.wait()
                raise RecorderError(f"the MCAP writer did not finish within {timeout} s; "
                                    f"the data is in {self.part_path} (pendhil log "
                                    "recover)") from exc
            for line in out.decode(errors="replace").splitlines():
                if line.startswith("{"):
                    return Path(json.loads(line)["path"])
            raise RecorderError(f"the MCAP writer failed (exit {self._proc.returncode}); "
                                f"the data is in {self.part_path} (pendhil log recover)")
        assert self._thread is not None
        self._thread.join(timeout)
        if self._thread.is_alive() or not self._thread_result:
            raise RecorderError(f"the MCAP writer thread did not finish; the data is in "
                                f"{self.part_path} (pendhil log recover)")
        return Path(self._thread_result[0])

    def _cleanup_shm(self) -> None:
        if self._shm is not None:
            prod = getattr(self, "_producer", None)
            if prod is not None:  # closures still held by callers now drop their records
                prod.buf = None
                prod.state[1] = -1
            # the closures hold the buffer too: replaced by no-ops on close
            try:
                self._shm.close()
            except BufferError:
                pass
            if self._shm_named:
                try:
                    self._shm.unlink()
                except FileNotFoundError:  # the writer had unlinked it already
                    from multiprocessing import resource_tracker

                    resource_tracker.unregister(self._shm._name, "shared_memory")
            self._shm = None

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if not self._closed:
            if exc is None:
                self.close("ok")
            else:
                self.abort(exc)

    def __repr__(self) -> str:
        return f"Recorder({self.path or self.part_path}, scenario={self.scenario!r})"


__all__ = ["Recorder", "RecorderError", "TOPIC_BY_KEY", "reserve_path"]
