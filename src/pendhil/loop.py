"""The control loop, written once for every rig: read → estimate → control → write.

The loop never knows which rig it drives: :class:`FmuRig` in
co-simulation (virtual time), ``CanRig`` over a python-can bus in hardware-in-the-loop
(wall time). Who calls :meth:`ControlLoop.tick` decides the timing: the co-simulation
master between FMU steps, the HIL runner at 1 kHz deadlines.

Sign convention: u = Kp x + w, u in volts relative to the valve neutral.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

#: Controller status flags (bit field), shared by the blocks, the recorder and the logs.
FLAG_SATURATED = 1  # the requested u was outside the output limits and was clamped
FLAG_ANTIWINDUP = 2  # the anti-windup acted on the integrator this step
FLAG_HELD = 4  # output held (fault input or non-finite state): hold-last or safe value
FLAG_RATE_LIMITED = 8  # the rate limit clamped the change of u
FLAG_SAFE = 16  # the loop is in its safe state (valve neutral, controller held)

#: |θ| (rad from upright) beyond which the pendulum has *fallen*: the ONE threshold used by
#: the metrics (``fell_at``), the co-simulation's stop and the HIL watchdog.
THETA_FALL = 0.5


@dataclass(slots=True)
class Measurement:
    """What a rig returns from :meth:`Rig.read` (SI units).

    ``x``, ``theta`` and ``F`` are the measured outputs y = [x, θ, F] of eq. (25).
    ``state`` is the true six-state vector when the rig knows it (the FMU rig; the paper's
    full-state assumption), else ``None``. ``valid`` is False when the rig could not give
    fresh, trustworthy data this cycle (stale or rejected frames); ``t`` is the sample
    time of the measurement on the loop's clock, ``t_rx`` the wall-clock time the newest
    data arrived (NaN when not applicable).
    """

    t: float
    x: float
    theta: float
    F: float
    valid: bool = True
    state: tuple[float, float, float, float, float, float] | None = None
    t_rx: float = math.nan


class Rig(Protocol):
    """A plant the loop can drive: the FMU in co-simulation, a CAN node in HIL."""

    def read(self) -> Measurement:
        """The newest measurement (never blocks longer than the rig's own timeout)."""
        ...

    def write(self, u: float) -> None:
        """Apply the valve command u (V, relative to neutral) for the next period."""
        ...

    def safe(self) -> None:
        """Take the actuator to its safe state (valve neutral) and keep it there."""
        ...


class Controller(Protocol):
    """A discrete control block (state-PI or state-P) stepped once per period."""

    flags: int

    def step(self, x: Sequence[float], ref: Sequence[float] | None = None) -> float:
        """u for the state (estimate) x; advances the block's internal state."""
        ...

    def hold(self) -> float:
        """The held output (hold-last or safe) without advancing; sets FLAG_HELD."""
        ...


class ControlBlock(Controller, Protocol):
    """A :class:`Controller` whose last step's values the co-simulation records: the
    output u (V), the requested output u_req (V) and the integrator w (V)
    (``pendhil.control.StatePI``/``StateP``, or the controller FMU driven as a block)."""

    u: float
    u_req: float
    w: float


class Estimator(Protocol):
    """Reconstructs the six states from a measurement and the last applied input."""

    def update(self, m: Measurement, u_prev: float) -> Sequence[float]:
        """x̂ for this period (the estimate the controller uses now)."""
        ...


class Recorder(Protocol):
    """Where a session's records go: what ``pendhil.log.Recorder`` provides (SI units,
    session time t in s). The loop writes plant, measurement, estimate and controller;
    the sessions around it the disturbance, CAN frames, cycle timing and events.

    A recorder that also has ``tick_writer(*topics)`` (``pendhil.log.Recorder`` does) is
    written through it by the loop: ONE call per tick for the plant state (when
    :meth:`ControlLoop.tick` is given it), the measurement, the estimate and the
    controller output. Others get one call per topic.
    """

    def plant(self, t: float, x: float, x_dot: float, theta: float, theta_dot: float,
              F: float, F_dot: float, p_A: float, p_B: float, F_fr: float) -> None: ...

    def measurement(self, t: float, x: float, theta: float, F: float, valid: bool) -> None: ...

    def estimate(self, t: float, x1: float, x2: float, x3: float, x4: float, x5: float,
                 x6: float) -> None: ...

    def controller(self, t: float, u_req: float, u_applied: float, w: float,
                   flags: int) -> None: ...

    def disturbance(self, t: float, F_dist: float, tau_dist: float) -> None: ...

    def can(self, t: float, can_id: int, data: bytes, rx: bool, cls: int) -> None: ...

    def timing(self, t: float, lateness: float, cycle: float, latency: float,
               overrun: bool) -> None: ...

    def event(self, t: float, level: str, name: str, message: str) -> None: ...


#: The topics of the loop's ONE record per tick (with a recorder that has ``tick_writer``):
#: plant state only when ``tick`` gets ``truth``, estimate only with an estimator.
LOOP_TICK_TOPICS = ("plant", "measurement", "estimate", "controller")

#: ``emit(t, truth, m, x, u_req, u_applied, w, flags)``: one tick's records
TickEmit = Callable[[float, Sequence[float] | None, Measurement, Sequence[float] | None,
                  float, float, float, int], None]


def tick_emitter(recorder: Recorder) -> TickEmit:
    """How the loop records a tick with ``recorder``, decided once: through its
    ``tick_writer`` (one call per tick, one writer per shape of tick) or one call per
    topic. The measurement carries its own sample time ``m.t`` (NaN — nothing ever
    arrived — falls back to the tick time)."""
    tw = getattr(recorder, "tick_writer", None)
    if callable(tw):
        w_pmec = tw(*LOOP_TICK_TOPICS)
        w_pmc = tw("plant", "measurement", "controller")
        w_mec = tw("measurement", "estimate", "controller")
        w_mc = tw("measurement", "controller")

        def emit(t: float, truth: Sequence[float] | None, m: Measurement,
                 x: Sequence[float] | None, u_req: float, u_applied: float, w: float,
                 flags: int) -> None:
            tm = m.t if m.t == m.t else t
            if x is None:
                if truth is None:
                    w_mc(t, tm, m.x, m.theta, m.F, m.valid, u_req, u_applied, w, flags)
                else:
                    w_pmc(t, truth, tm, m.x, m.theta, m.F, m.valid, u_req, u_applied, w,
                          flags)
            elif truth is None:
                w_mec(t, tm, m.x, m.theta, m.F, m.valid, x, u_req, u_applied, w, flags)
            else:
                w_pmec(t, truth, tm, m.x, m.theta, m.F, m.valid, x, u_req, u_applied, w,
                       flags)
        return emit

    def per_topic(t: float, truth: Sequence[float] | None, m: Measurement,
                  x: Sequence[float] | None, u_req: float, u_applied: float, w: float,
                  flags: int) -> None:
        if truth is not None:
            recorder.plant(t, *truth)
        recorder.measurement(m.t if m.t == m.t else t, m.x, m.theta, m.F, m.valid)
        if x is not None:
            recorder.estimate(t, x[0], x[1], x[2], x[3], x[4], x[5])
        recorder.controller(t, u_req, u_applied, w, flags)
    return per_topic


class ControlLoop:
    """read → estimate → control → write, once per :meth:`tick` (the same code in
    co-simulation and HIL).

    ``rig`` gives measurements and takes the command; ``controller`` is a block such as
    ``pendhil.control.StatePI``; ``estimator`` (optional) reconstructs the state from
    y = [x, θ, F] — without one the loop uses the rig's true state ``Measurement.state``
    (the paper's full-state assumption) and holds when there is none. ``ref`` is the
    state set-point handed to the controller (None: the origin). ``recorder`` (optional,
    may be attached later: ``loop.recorder = rec``) receives the measurement, the estimate
    and the controller's output every tick — with ``pendhil.log.Recorder`` in ONE call
    per tick (its ``tick_writer``), together with the true plant state when the caller
    passes it to :meth:`tick`.

    Per tick: an invalid measurement (``valid`` False) or a missing state holds the
    controller (``Controller.hold``: hold-last or safe output, FLAG_HELD) while the
    estimator keeps predicting with the applied input. If the rig has a method
    ``applied() -> float`` (the actuator value really applied for the last command, V),
    the loop hands it to the controller's ``track`` (tracking anti-windup) and records it
    as ``u_applied``; otherwise ``u_applied`` is the command written. :meth:`enter_safe`
    puts the rig in its safe state and keeps it there: later ticks still read and record
    (FLAG_SAFE) but write nothing until :meth:`leave_safe`.

    Attributes after a tick: ``measurement`` (the rig's measurement, as returned by
    ``read()``), ``x_hat`` (the raw state estimate of the tick — the estimator's output,
    or the rig's true state without an estimator; None if there was none; NOT checked, so
    possibly non-finite: what a watchdog should look at), ``x`` (the state the controller
    used; None when it held or in the safe state), ``u`` (the command written), ``ticks``,
    ``held_ticks``.
    """

    def __init__(self, rig: Rig, controller: Controller, estimator: Estimator | None = None,
                 recorder: Recorder | None = None, *,
                 ref: Sequence[float] | None = None) -> None:
        self.rig = rig
        self.controller = controller
        self.estimator = estimator
        self.recorder = recorder
        self.ref = None if ref is None else tuple(float(v) for v in ref)
        #: the last command written to the rig (V); the estimator's u_{k−1}
        self.u = 0.0
        #: the state the controller used in the last tick (None when it held)
        self.x: Sequence[float] | None = None
        #: the raw estimate of the last tick (unchecked: may be non-finite; None: none)
        self.x_hat: Sequence[float] | None = None
        #: the last measurement read
        self.measurement: Measurement | None = None
        self.in_safe = False
        self.ticks = 0
        self.held_ticks = 0

    # the rig, the controller and the recorder are properties: the tick uses methods bound
    # once here (not looked up per tick), so re-assigning one rebinds them

    @property
    def rig(self) -> Rig:
        """The plant the loop drives (re-assignable)."""
        return self._rig

    @rig.setter
    def rig(self, rig: Rig) -> None:
        self._rig = rig
        self._read = rig.read
        self._write = rig.write
        applied = getattr(rig, "applied", None)
        self._applied = applied if callable(applied) else None

    @property
    def controller(self) -> Controller:
        """The control block (re-assignable)."""
        return self._ctrl

    @controller.setter
    def controller(self, controller: Controller) -> None:
        self._ctrl = controller
        self._step = controller.step
        self._hold = controller.hold
        track = getattr(controller, "track", None)
        self._track = track if callable(track) else None

    @property
    def recorder(self) -> Recorder | None:
        """Where the ticks are recorded (None: nowhere; re-assignable)."""
        return self._rec

    @recorder.setter
    def recorder(self, recorder: Recorder | None) -> None:
        self._rec = recorder
        self._emit: TickEmit | None = None if recorder is None else tick_emitter(recorder)

    def tick(self, t: float, truth: Sequence[float] | None = None) -> float:
        """One period at loop time t (s): returns the command written (V).

        ``truth``: the true plant state at t when the caller simulates the plant (the 9
        values of the ``/plant/state`` topic: x, x_dot, theta, theta_dot, F, F_dot, p_A,
        p_B, F_fr — ``FmuPlant.outputs()``), recorded in the same call as the rest of the
        tick; None: no plant record. Guarantees exactly one ``rig.read()`` and, outside the
        safe state, exactly one ``rig.write(u)``; never raises for bad data (non-finite
        values hold the output).
        """
        m = self._read()
        self.measurement = m
        self.ticks += 1
        est = self.estimator
        if est is not None:
            x: Sequence[float] | None = est.update(m, self.u)
        else:
            x = m.state
        self.x_hat = x
        ctrl = self._ctrl
        emit = self._emit
        if self.in_safe:
            self.x = None
            if emit is not None:
                emit(t, truth, m, None, math.nan, self.u, getattr(ctrl, "w", 0.0), FLAG_SAFE)
            return self.u
        if m.valid and x is not None:
            u = self._step(x, self.ref)
        else:
            u = self._hold()
        flags = ctrl.flags
        if flags & FLAG_HELD:
            self.held_ticks += 1
            self.x = None
        else:
            self.x = x
        self._write(u)
        self.u = u
        if self._applied is not None:
            u_applied = self._applied()
            if self._track is not None:
                self._track(u_applied)
                flags = ctrl.flags
        else:
            u_applied = u
        if emit is not None:
            emit(t, truth, m, x if est is not None else None, getattr(ctrl, "u_req", u),
                 u_applied, getattr(ctrl, "w", 0.0), flags)
        return u

    def enter_safe(self) -> None:
        """Valve to neutral through ``rig.safe()`` and stay there (ticks write nothing)."""
        self._rig.safe()
        self.in_safe = True
        self.u = 0.0

    def leave_safe(self) -> None:
        """Resume control: the controller is reset (w = 0, output from neutral)."""
        reset = getattr(self._ctrl, "reset", None)
        if callable(reset):
            reset()
        self.in_safe = False
