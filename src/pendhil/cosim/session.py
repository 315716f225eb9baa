"""One co-simulation run: FMU plant + ControlLoop at the controller's period Ts.

Per period k (t_k = k·Ts): the disturbance inputs for [t_k, t_k+1) are set,
:meth:`ControlLoop.tick` reads the plant's outputs at t_k, estimates, computes u_k, writes
it and records the tick — plant state, measurement, estimate, controller output — in one
recorder call, then the FMU advances by Ts with u_k held (zero-order hold, the same
timing as the rig). A failing FMU call stops the run cleanly: what was computed up to
then is returned and recorded.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..fmu import FmuError
from ..loop import FLAG_SATURATED, THETA_FALL, ControlLoop, Recorder
from ..scenario import BuiltRun
from ..scenario.build import EDGE_TOLERANCE
from ..stream import EXACT_SAMPLES, BoundedTrace
from ..stream.trace import CHUNK
from .plant import OUTPUTS, FmuPlant
from .rig import FmuRig, QuantisingSensors, WireSensors
from .signals import MappedFmu

RunStatus = Literal["ok", "fell", "error"]
#: Which loop steps a run: the C loop (:mod:`.native`) or the Python reference.
LoopKind = Literal["native", "python"]
LOOPS: tuple[LoopKind, ...] = ("native", "python")
DEFAULT_LOOP: LoopKind = "native"

log = logging.getLogger(__name__)


@dataclass
class RunResult:
    """Arrays and summary of one run (t has N samples; X is N×6 in eq. 22 order).

    A run of more than ``exact_samples`` steps (:class:`SimSession`) keeps evenly
    decimated arrays (``pendhil.stream.BoundedTrace``): ``samples`` is then larger than
    ``len(t)``, ``streamed`` holds the run's streamed metrics and ``saturated_steps``
    counts every step."""

    label: str
    t: NDArray[np.float64]
    X: NDArray[np.float64]
    u: NDArray[np.float64]
    u_req: NDArray[np.float64]
    w: NDArray[np.float64]
    flags: NDArray[np.int64]
    outputs: NDArray[np.float64]  # N×9, the FMU outputs in OUTPUTS order
    xhat: NDArray[np.float64] | None
    u_limit: float
    status: RunStatus
    message: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    log_path: Path | None = None
    gains: dict[str, Any] = field(default_factory=dict)
    dropped: int = 0
    samples: int = 0  # steps run (len(t) unless decimated)
    streamed: dict[str, Any] | None = None  # metrics of every step when decimated
    saturated_steps: int | None = None  # steps with FLAG_SATURATED, counted streaming
    #: wall time of the step loop alone (s): ticks and FMU steps, not building or arrays
    loop_s: float = 0.0


class DelayedRig:
    """A rig whose valve command reaches the plant ``cycles`` periods late: ``write(u_k)``
    applies u_{k−cycles} (0 V before the first ``cycles`` writes), like a transport delay
    of whole controller periods; reads and the safe state pass straight through."""

    def __init__(self, rig: FmuRig, cycles: int) -> None:
        if cycles < 1:
            raise ValueError(f"a delay line needs at least one cycle, got {cycles}")
        self.rig = rig
        self.read = rig.read
        self.safe = rig.safe
        applied = getattr(rig, "applied", None)
        if callable(applied):
            self.applied = applied
        self._queue: deque[float] = deque([0.0] * cycles)
        self._write = rig.write

    def write(self, u: float) -> None:
        """Queue u; the plant gets the command written ``cycles`` writes ago."""
        q = self._queue
        q.append(u)
        self._write(q.popleft())

    @property
    def pending(self) -> tuple[float, ...]:
        """The ``cycles`` commands (V) written but not yet applied, oldest first: the next
        :meth:`write` applies the first. Settable (the same number of commands), for a
        driver that ran the delay line itself (the native loop)."""
        return tuple(self._queue)

    @pending.setter
    def pending(self, commands: Sequence[float]) -> None:
        if len(commands) != len(self._queue):
            raise ValueError(f"the delay line holds {len(self._queue)} commands, "
                             f"got {len(commands)}")
        self._queue.clear()
        self._queue.extend(float(u) for u in commands)


class SimSession:
    """The FMU plant, its rig and the control loop of one built run; a context manager
    (the plant is closed on exit unless it was handed in). ``recorder`` (optional)
    receives every record and event of the run. ``plant``: an open :class:`FmuPlant` to
    reuse — it is reset (:meth:`FmuPlant.reset`) to the run's parameters and initial
    state, which gives the run a fresh instance gives, and stays open. ``delay``: whole
    periods between the controller's command and the valve (:class:`DelayedRig`).
    ``exact_samples``: steps kept exactly in the result's arrays (past it they are
    decimated and the metrics streamed: memory stays bounded). Raises :class:`FmuError`
    when the FMU cannot be loaded."""

    def __init__(self, built: BuiltRun, *, fmu: str | Path | MappedFmu | None = None,
                 recorder: Recorder | None = None, plant: FmuPlant | None = None,
                 delay: int = 0, exact_samples: int = EXACT_SAMPLES) -> None:
        run = built.run
        self.exact_samples = exact_samples
        self.built = built
        self.recorder = recorder
        start = dict(zip(OUTPUTS[:6], run.x0, strict=True))
        self._owns_plant = plant is None
        if plant is None:
            self.plant = FmuPlant(run.plant, fmu, start)
        else:
            plant.reset(run.plant, start)
            self.plant = plant
        sensors: QuantisingSensors | WireSensors = (
            WireSensors(run.plant) if run.sensors.wire
            else QuantisingSensors(run.sensors.resolution, run.sensors.noise,
                                   run.sensors.seed))
        est = built.estimator
        self.rig = FmuRig(self.plant, sensors=sensors, full_state=est is None,
                          track_force=run.controller.antiwindup == "tracking")
        rig: FmuRig | DelayedRig = self.rig if delay == 0 else DelayedRig(self.rig, delay)
        self.loop = ControlLoop(rig, built.block, est, recorder)

    def __enter__(self) -> SimSession:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Free the FMU instance unless it was handed in (idempotent)."""
        if self._owns_plant:
            self.plant.close()

    def _disturb(self, k: int, t: float) -> float:
        """Apply (and record) the disturbance inputs at step k; returns the next change."""
        sched, rec = self.built.schedule, self.recorder
        F_d, tau_d = sched.at(t)
        self.rig.disturb(F_d, tau_d)
        if rec is not None:
            rec.disturbance(t, F_d, tau_d)
            if k > 0:
                rec.event(t, "info", "disturbance", f"F_dist={F_d:g} N, tau_dist={tau_d:g} N·m")
        return sched.next_change(t)

    def run(self, *, progress: Callable[[int], None] | None = None,
            stop_on_fall: bool = True, loop: LoopKind = DEFAULT_LOOP) -> RunResult:
        """Run the scenario's duration; never raises for an FMU failure during the run
        (status "error", the message names it). ``progress(n)`` is called with the
        number of steps done every 100 steps. Stops when |θ| > THETA_FALL (status
        "fell") unless ``stop_on_fall`` is False. ``loop``: ``"native"`` runs the steps
        in the C loop (:mod:`.native`; the same numbers, bit for bit) where the run
        allows it (:func:`.native.unsupported`, else in Python), ``"python"`` below.

        The arrays of the result are filled in place per step (pre-sized lists of
        ``CHUNK`` steps, cheaper per step than numpy item assignment), each full chunk
        handed to a :class:`~pendhil.stream.BoundedTrace` (bounded memory).
        """
        if loop not in LOOPS:
            raise ValueError(f"loop must be one of {LOOPS}, got {loop!r}")
        if loop == "native":
            from . import native

            why = native.unsupported(self)
            if why is None:
                try:
                    native.library()
                except native.NativeLoopError as exc:  # no compiler, no packaged library
                    log.warning("the native loop is unavailable, the Python loop runs "
                                "(the same numbers, slower): %s", exc)
                else:
                    return native.run_native(self, progress=progress,
                                             stop_on_fall=stop_on_fall)
            else:
                log.info("run %r in the Python loop: %s", self.built.run.label, why)
        return self._run_python(progress, stop_on_fall)

    def _run_python(self, progress: Callable[[int], None] | None,
                    stop_on_fall: bool) -> RunResult:
        """The Python loop (the reference): :meth:`ControlLoop.tick` and the FMU step."""
        built, rec, plant, loop = self.built, self.recorder, self.plant, self.loop
        run, block, gains, ts = built.run, built.block, built.gains, built.ts
        n_steps = built.scenario.steps
        n_max = n_steps + 1
        size = min(n_max, CHUNK)
        rows: list[Any] = [None] * size
        us = [0.0] * size
        ureq = [0.0] * size
        ws = [0.0] * size
        fl = [0] * size
        xh: list[Any] | None = [None] * size if built.estimator is not None else None
        trace = self.new_trace()
        base = 0  # the step of rows[0]

        def flush(m: int) -> None:
            _flush(trace, (base + np.arange(m, dtype=np.float64)) * ts,
                   rows[:m], us[:m], ureq[:m], ws[:m], fl[:m], None if xh is None else xh[:m])
        nan6 = (math.nan,) * 6
        n = 0  # samples filled
        status: RunStatus = "ok"
        message = ""
        if rec is not None:
            rec.event(0.0, "info", "start", f"run {run.label!r}: {gains['type']} "
                      f"({gains.get('member', gains.get('source'))}), ts={ts}, "
                      f"{n_steps} steps")
        # the per-step calls bound once (the loop below runs at ~µs per step)
        tick, step = loop.tick, plant.step
        fall = THETA_FALL if stop_on_fall else math.inf
        stop_x = run.plant.stroke - 1e-6  # the end stop (the metrics count it as the fall)
        t_stop: float | None = None
        next_change = 0.0  # the schedule's first change point
        t_loop = time.perf_counter()
        try:
            for k in range(n_max):
                j = k - base
                if j == size:
                    flush(size)
                    base, j = k, 0
                t = k * ts
                if t + EDGE_TOLERANCE >= next_change:
                    next_change = self._disturb(k, t)
                o = plant.last  # the outputs at t: recorded as /plant/state by the tick
                u = tick(t, o)
                rows[j] = o
                us[j] = u
                ureq[j] = block.u_req
                ws[j] = block.w
                fl[j] = block.flags
                if xh is not None:
                    xv = loop.x
                    xh[j] = nan6 if xv is None else tuple(xv)
                n = k + 1
                if t_stop is None and abs(o[0]) >= stop_x:
                    t_stop = t
                    if rec is not None:
                        rec.event(t, "warning", "end-stop",
                                  f"slider at the end stop, x = {o[0]:g} m")
                if abs(o[2]) > fall:
                    status = "fell"
                    message = f"|theta| > {THETA_FALL} rad at t = {t:.3f} s"
                    if t_stop is not None:
                        message = f"slider at the end stop at t = {t_stop:.3f} s; " + message
                    if rec is not None:
                        rec.event(t, "warning", "fell", message)
                    break
                if k == n_steps:
                    break
                step(ts)
                if progress is not None and k % 100 == 99:
                    progress(100)
        except FmuError as exc:
            status, message = "error", str(exc)
            if rec is not None:
                rec.event(plant.time, "error", "fmu", message)
        loop_s = time.perf_counter() - t_loop
        flush(n - base)
        return self.result(trace, status, message, loop_s)

    # ---- what either loop fills and returns ---------------------------------------------
    def new_trace(self) -> BoundedTrace:
        """An empty bounded trace of this run's per-step columns: ``t`` (s), ``outputs``
        (the 9 FMU outputs, :data:`OUTPUTS` order), ``u``, ``u_req``, ``w`` (V),
        ``flags`` and, with an estimator, ``xhat`` (6 states); exact up to
        ``exact_samples`` steps, measured with the run's metric options."""
        widths = {"t": 0, "outputs": len(OUTPUTS), "u": 0, "u_req": 0, "w": 0, "flags": 0}
        if self.built.estimator is not None:
            widths["xhat"] = 6
        return BoundedTrace(widths, bound=self.exact_samples,
                            metrics_options=self.built.metrics, x_column="outputs",
                            counters={"saturated": _count_saturated})

    def result(self, trace: BoundedTrace, status: RunStatus, message: str,
               loop_s: float) -> RunResult:
        """The RunResult of this run whose every step is in ``trace`` (:meth:`new_trace`,
        filled by either loop); ``loop_s`` the step loop's wall time (s). Its arrays are
        views of the trace's, no copies (``X`` is the first six columns of ``outputs``)."""
        run, gains = self.built.run, self.built.gains
        a = trace.arrays()
        out = a["outputs"].reshape(-1, len(OUTPUTS))
        t_arr: NDArray[np.float64] = a["t"].reshape(-1)
        return RunResult(
            label=run.label, t=t_arr, X=out[:, :6], u=a["u"].reshape(-1),
            u_req=a["u_req"].reshape(-1), w=a["w"].reshape(-1),
            flags=a["flags"].reshape(-1).astype(np.int64, copy=False), outputs=out,
            xhat=None if "xhat" not in a else a["xhat"].reshape(-1, 6),
            u_limit=run.u_limit(), status=status, message=message, gains=gains,
            samples=trace.n, streamed=None if trace.exact or trace.n < 2 else trace.metrics(),
            saturated_steps=trace.counts["saturated"], loop_s=loop_s)


def _count_saturated(chunk: Any) -> int:
    return int(np.count_nonzero(np.asarray(chunk["flags"], dtype=np.int64) & FLAG_SATURATED))


def _flush(trace: BoundedTrace, t: NDArray[np.float64], rows: list[Any], us: list[float],
           ureq: list[float], ws: list[float], fl: list[int], xh: list[Any] | None) -> None:
    """Hand one chunk of steps (the filled part of the per-step lists) to the trace."""
    cols: dict[str, Any] = {
        "t": t, "outputs": np.array(rows, dtype=float).reshape(-1, len(OUTPUTS)),
        "u": us, "u_req": ureq, "w": ws, "flags": fl}
    if xh is not None:
        cols["xhat"] = np.array(xh, dtype=float).reshape(-1, 6)
    trace.add(cols)


def simulate(built: BuiltRun, *, fmu: str | Path | MappedFmu | None = None,
             recorder: Recorder | None = None, progress: Callable[[int], None] | None = None,
             stop_on_fall: bool = True, plant: FmuPlant | None = None,
             delay: int = 0, exact_samples: int = EXACT_SAMPLES,
             loop: LoopKind = DEFAULT_LOOP) -> RunResult:
    """Run one built run on the FMU (:class:`SimSession`, ``plant``, ``delay`` and
    ``exact_samples`` as there; ``loop`` as in :meth:`SimSession.run`); raises
    :class:`FmuError` only before the first step (bad FMU)."""
    with SimSession(built, fmu=fmu, recorder=recorder, plant=plant, delay=delay,
                    exact_samples=exact_samples) as session:
        return session.run(progress=progress, stop_on_fall=stop_on_fall, loop=loop)
