"""One co-simulation run: FMU plant + ControlLoop at the controller's period Ts.

Per period k (t_k = k·Ts): the disturbance inputs for [t_k, t_k+1) are set,
:meth:`ControlLoop.tick` reads the plant's outputs at t_k, estimates, computes u_k, writes
it and records the tick — plant state, measurement, estimate, controller output — in one
recorder call, then the FMU advances by Ts with u_k held (zero-order hold, the same
timing as the rig). A failing FMU call stops the run cleanly: what was computed up to
then is returned and recorded.
"""

from __future__ import annotations

import math
import time
from array import array
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..fmu import FmuError
from ..loop import THETA_FALL, ControlLoop, Recorder
from ..scenario import BuiltRun
from ..scenario.build import EDGE_TOLERANCE
from .plant import OUTPUTS, FmuPlant
from .rig import FmuRig, QuantisingSensors, WireSensors
from .signals import MappedFmu

RunStatus = Literal["ok", "fell", "error"]


@dataclass
class RunResult:
    """Arrays and summary of one run (t has N samples; X is N×6 in eq. 22 order)."""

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


class SimSession:
    """The FMU plant, its rig and the control loop of one built run; a context manager
    (the plant is closed on exit unless it was handed in). ``recorder`` (optional)
    receives every record and event of the run. ``plant``: an open :class:`FmuPlant` to
    reuse — it is reset (:meth:`FmuPlant.reset`) to the run's parameters and initial
    state, which gives the run a fresh instance gives, and stays open. ``delay``: whole
    periods between the controller's command and the valve (:class:`DelayedRig`).
    Raises :class:`FmuError` when the FMU cannot be loaded."""

    def __init__(self, built: BuiltRun, *, fmu: str | Path | MappedFmu | None = None,
                 recorder: Recorder | None = None, plant: FmuPlant | None = None,
                 delay: int = 0) -> None:
        run = built.run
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
            stop_on_fall: bool = True) -> RunResult:
        """Run the scenario's duration; never raises for an FMU failure during the run
        (status "error", the message names it). ``progress(n)`` is called with the
        number of steps done every 100 steps. Stops when |θ| > THETA_FALL (status
        "fell") unless ``stop_on_fall`` is False.

        The arrays of the result are filled in place per step (pre-sized lists, and flat
        ``array('d')`` buffers for the outputs and estimates that numpy then reads without
        a copy; cheaper per step than numpy item assignment, and no tuple per sample).
        """
        built, rec, plant, loop = self.built, self.recorder, self.plant, self.loop
        run, block, gains, ts = built.run, built.block, built.gains, built.ts
        n_steps = built.scenario.steps
        n_max = n_steps + 1
        obuf = array("d")  # the outputs, 9 per sample, appended in place (no tuple kept)
        oext = obuf.extend
        us = [0.0] * n_max
        ureq = [0.0] * n_max
        ws = [0.0] * n_max
        fl = [0] * n_max
        xbuf = array("d") if built.estimator is not None else None  # 6 per sample
        xext = xbuf.extend if xbuf is not None else None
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
                t = k * ts
                if t + EDGE_TOLERANCE >= next_change:
                    next_change = self._disturb(k, t)
                o = plant.last  # the outputs at t: recorded as /plant/state by the tick
                u = tick(t, o)
                oext(o)
                us[k] = u
                ureq[k] = block.u_req
                ws[k] = block.w
                fl[k] = block.flags
                if xext is not None:
                    xv = loop.x
                    xext(nan6 if xv is None else xv)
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
        out = np.frombuffer(obuf, dtype=np.float64).reshape(-1, len(OUTPUTS))[:n]
        xhat = (None if xbuf is None
                else np.frombuffer(xbuf, dtype=np.float64).reshape(-1, 6)[:n])
        t_arr: NDArray[np.float64] = np.arange(n, dtype=np.float64) * ts
        return RunResult(
            label=run.label, t=t_arr, X=out[:, :6].copy(), u=np.array(us[:n]),
            u_req=np.array(ureq[:n]), w=np.array(ws[:n]),
            flags=np.array(fl[:n], dtype=np.int64), outputs=out,
            xhat=xhat,
            u_limit=run.u_limit(), status=status, message=message, gains=gains,
            loop_s=loop_s)


def simulate(built: BuiltRun, *, fmu: str | Path | MappedFmu | None = None,
             recorder: Recorder | None = None, progress: Callable[[int], None] | None = None,
             stop_on_fall: bool = True, plant: FmuPlant | None = None,
             delay: int = 0) -> RunResult:
    """Run one built run on the FMU (:class:`SimSession`, ``plant`` and ``delay`` as
    there); raises :class:`FmuError` only before the first step (bad FMU)."""
    with SimSession(built, fmu=fmu, recorder=recorder, plant=plant,
                    delay=delay) as session:
        return session.run(progress=progress, stop_on_fall=stop_on_fall)
