"""Discrete control blocks stepped once per period Ts: state-PI (the paper) and state-P.

State-PI (paper eq. 3, one scalar integrator as in DESIGN.md §3)::

    e_k     = x_k − r_k                       (r: state set-point, 0 by default)
    u_req_k = Kp·e_k + w_k                    (V, relative to the valve neutral)
    u_k     = shape(u_req_k)                  (output limits, then optional rate limit)
    w_{k+1} = w_k + Ts·KI·e_k  (+ anti-windup correction)

With gains from a discrete design at Ts (``pendhil.design.statepi_gains(..., ts=Ts)``)
the closed loop of this recursion with the ZOH plant has the designed z-poles.

State-P (Ackermann, u = −K x in python-control's convention)::

    u_req_k = −K·e_k,   u_k = shape(u_req_k)

Both blocks implement :class:`pendhil.loop.Controller`. ``step`` works on plain Python
floats (tuples of gains, no numpy, no containers built per step): a 6-state step costs
about a microsecond. A non-finite state or a fault input gives the held output (the last
output, or the safe output u_safe = valve neutral) and leaves the block's state unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

from ..errors import PendhilError
from ..loop import FLAG_ANTIWINDUP, FLAG_HELD, FLAG_RATE_LIMITED, FLAG_SATURATED
from ..plant import PendulumParams

#: Anti-windup mode of :class:`StatePI` (see its docstring); ANTIWINDUP_MODES lists them.
AntiWindup = Literal["none", "clamping", "back-calculation", "tracking"]
ANTIWINDUP_MODES: tuple[AntiWindup, ...] = get_args(AntiWindup)
#: What a block outputs on a fault input: "hold" the last output, or "safe" (u_safe).
FaultOutput = Literal["hold", "safe"]
FAULT_OUTPUTS: tuple[FaultOutput, ...] = get_args(FaultOutput)

#: Default back-calculation / tracking gain Kb, 1/s: the integrator follows the actuator
#: with a 10 ms time constant (10 periods at 1 kHz), fast against the closed loop's
#: slowest poles (≈ 1 s) and slow enough not to chatter on one saturated sample.
DEFAULT_KB = 100.0

_isfinite = math.isfinite
_INF = math.inf


class ControlConfigError(PendhilError, ValueError):
    """A control block was configured with a meaningless value (named in the message)."""


@dataclass(frozen=True)
class StepLaw:
    """The exact floats a block's :meth:`~StatePI.step` computes with (read-only; a twin of
    the block, such as the native loop, that computes with these gives its u bit for bit).

    ``gain``: the row multiplying e = x − r into u_req (V per state unit): Kp for
    :class:`StatePI`, −K for :class:`StateP`. ``ts_ki``: Ts·KI, the integrator's increment
    per unit of e (V per state unit; zeros for StateP). ``ts_kb``: Ts·Kb (dimensionless;
    0 for StateP). ``antiwindup``: the mode the step applies (one of
    :data:`ANTIWINDUP_MODES`). ``du``: the largest change of u per step, V (rate_limit·Ts;
    inf without a rate limit)."""

    gain: tuple[float, ...]
    ts_ki: tuple[float, ...]
    ts_kb: float
    antiwindup: AntiWindup
    du: float


@dataclass(frozen=True)
class BlockState:
    """Everything a block carries from one step to the next: the integrator ``w`` (V; 0
    for :class:`StateP`), the last output ``u`` and request ``u_req`` (V), the last step's
    ``flags`` (``pendhil.loop.FLAG_*``), the steps taken ``k``, and ``tracked``: whether
    :meth:`StatePI.track` has corrected w for the last output already (a second call in
    the same period does nothing; always False for StateP)."""

    w: float
    u: float
    u_req: float
    flags: int
    k: int
    tracked: bool = False


def _as_gains(name: str, values: Any) -> tuple[float, ...]:
    try:
        seq = [float(v) for v in values]
    except (TypeError, ValueError) as exc:
        raise ControlConfigError(f"{name} must be a sequence of numbers: {exc}") from None
    if not seq:
        raise ControlConfigError(f"{name} must not be empty")
    if not all(math.isfinite(v) for v in seq):
        raise ControlConfigError(f"{name} must be finite, got {seq}")
    return tuple(seq)


class _OutputStage:
    """Output limits, rate limit, hold/safe handling and flags shared by both blocks."""

    def __init__(
        self,
        n: int,
        ts: float,
        u_min: float | None,
        u_max: float | None,
        rate_limit: float | None,
        on_fault: FaultOutput,
        u_safe: float,
    ) -> None:
        if not (isinstance(ts, (int, float)) and math.isfinite(ts) and ts > 0.0):
            raise ControlConfigError(f"ts must be a positive number of seconds, got {ts!r}")
        umax_default = PendulumParams().u_max
        lo = -umax_default if u_min is None else float(u_min)
        hi = umax_default if u_max is None else float(u_max)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ControlConfigError(f"output limits need u_min < u_max, got [{lo}, {hi}]")
        if rate_limit is not None and not (math.isfinite(rate_limit) and rate_limit > 0.0):
            raise ControlConfigError(f"rate_limit must be > 0 V/s or None, got {rate_limit!r}")
        if on_fault not in FAULT_OUTPUTS:
            raise ControlConfigError(f"on_fault must be one of {FAULT_OUTPUTS}, got {on_fault!r}")
        if not (math.isfinite(u_safe) and lo <= u_safe <= hi):
            raise ControlConfigError(f"u_safe={u_safe!r} must lie within [{lo}, {hi}]")
        self.n = n
        self.ts = float(ts)
        self.u_min = lo
        self.u_max = hi
        self.rate_limit = None if rate_limit is None else float(rate_limit)
        self._du = math.inf if rate_limit is None else float(rate_limit) * self.ts
        self.on_fault = on_fault
        self.u_safe = float(u_safe)
        #: last output u_k (V); the starting value is the safe output
        self.u = self.u_safe
        #: last requested (unlimited) output u_req_k (V)
        self.u_req = self.u_safe
        #: status bits of the last step (``pendhil.loop.FLAG_*``)
        self.flags = 0
        #: steps taken (held steps included)
        self.k = 0

    def _shape(self, u_req: float) -> float:
        """Clamp to the limits, then to the rate limit; sets the flags; returns u_k."""
        flags = 0
        u = u_req
        if u > self.u_max:
            u = self.u_max
            flags = FLAG_SATURATED
        elif u < self.u_min:
            u = self.u_min
            flags = FLAG_SATURATED
        last = self.u
        if u - last > self._du:
            u = last + self._du
            flags |= FLAG_RATE_LIMITED
        elif last - u > self._du:
            u = last - self._du
            flags |= FLAG_RATE_LIMITED
        self.flags = flags
        self.u_req = u_req
        self.u = u
        return u

    def hold(self) -> float:
        """The held output without advancing the block (sets FLAG_HELD).

        ``on_fault="hold"`` repeats the last output, ``"safe"`` gives u_safe (valve
        neutral, 0 V by default; it becomes the last output, so a rate limit resumes from
        it). The integrator is unchanged, so the block resumes where it stopped when the
        fault clears.
        """
        self.flags = FLAG_HELD
        self.k += 1
        if self.on_fault == "safe":
            self.u = self.u_safe
        return self.u


class StatePI(_OutputStage):
    """The paper's state-PI law as a discrete block with limits and anti-windup.

    Parameters (SI units, u in V relative to the valve neutral):

    Kp, KI      gains in the paper's convention u = Kp x + KI ∫x (length n each)
    ts          period, s (1e-3 on the rig)
    u_min/u_max output limits; default the valve range ±PendulumParams().u_max = ±5 V.
                The effective actuator limit is the force, ±PendulumParams().u_force_limit
                ≈ ±2.61 V (DESIGN.md §3): give that where anti-windup must act.
    rate_limit  largest |du/dt| of the output, V/s (None: no rate limit)
    antiwindup  "none"; "clamping" (conditional integration: the integrator stops while
                the output is limited and the integrand drives it further out);
                "back-calculation" (w += Ts·Kb·(u − u_req) with the block's own limited
                output u); "tracking" (the same with the actuator value actually applied,
                handed in by :meth:`track` after each step; without a ``track`` call in a
                period it falls back to the block's own limited output)
    Kb          back-calculation / tracking gain, 1/s (default 100)
    on_fault    "hold" (repeat the last output) or "safe" (output u_safe)
    u_safe      the safe output, V (0: valve neutral)
    w0          initial integrator value, V
    """

    def __init__(
        self,
        Kp: Iterable[float],
        KI: Iterable[float],
        ts: float,
        *,
        u_min: float | None = None,
        u_max: float | None = None,
        rate_limit: float | None = None,
        antiwindup: AntiWindup = "clamping",
        Kb: float = DEFAULT_KB,
        on_fault: FaultOutput = "hold",
        u_safe: float = 0.0,
        w0: float = 0.0,
    ) -> None:
        kp = _as_gains("Kp", Kp)
        ki = _as_gains("KI", KI)
        if len(kp) != len(ki):
            raise ControlConfigError(f"Kp has {len(kp)} entries but KI has {len(ki)}")
        if antiwindup not in ANTIWINDUP_MODES:
            raise ControlConfigError(
                f"antiwindup must be one of {ANTIWINDUP_MODES}, got {antiwindup!r}")
        if not (math.isfinite(Kb) and Kb > 0.0):
            raise ControlConfigError(f"Kb must be > 0 1/s, got {Kb!r}")
        super().__init__(len(kp), ts, u_min, u_max, rate_limit, on_fault, u_safe)
        self.Kp = kp
        self.KI = ki
        self.antiwindup = antiwindup
        self.Kb = float(Kb)
        # Ts·KI and Ts·Kb premultiplied: the per-step path only adds and multiplies.
        self._tki = tuple(self.ts * v for v in ki)
        self._tkb = self.ts * self.Kb
        self._mode = ANTIWINDUP_MODES.index(antiwindup)
        self._tracked = False
        if not math.isfinite(w0):
            raise ControlConfigError(f"w0 must be finite, got {w0!r}")
        #: integrator state w_k (V)
        self.w = float(w0)

    @property
    def law(self) -> StepLaw:
        """The floats :meth:`step` computes with (see :class:`StepLaw`)."""
        return StepLaw(self.Kp, self._tki, self._tkb, ANTIWINDUP_MODES[self._mode], self._du)

    def step(self, x: Sequence[float], ref: Sequence[float] | None = None) -> float:
        """u_k for the state x_k (and set-point r_k); advances w to w_{k+1}.

        A non-finite x (or Kp·x) gives :meth:`hold` and leaves w unchanged.
        """
        if ref is None and self.n == 6:  # the pendulum: unrolled, 2× faster than a loop
            x0, x1, x2, x3, x4, x5 = x
            a0, a1, a2, a3, a4, a5 = self.Kp
            b0, b1, b2, b3, b4, b5 = self._tki
            p = a0 * x0 + a1 * x1 + a2 * x2 + a3 * x3 + a4 * x4 + a5 * x5
            i = b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3 + b4 * x4 + b5 * x5
        elif ref is None:
            p = i = 0.0
            for kp, tki, xi in zip(self.Kp, self._tki, x, strict=True):
                p += kp * xi
                i += tki * xi
        else:
            p = i = 0.0
            for kp, tki, xi, ri in zip(self.Kp, self._tki, x, ref, strict=True):
                e = xi - ri
                p += kp * e
                i += tki * e
        if not _isfinite(p + i):  # NaN/inf in either (an overflow of the sum holds too)
            return self.hold()
        self._tracked = False
        w = self.w
        u_req = p + w
        if self._du == _INF and self.u_min < u_req < self.u_max:
            # the common case inline: inside the limits, no rate limit
            self.flags = 0
            self.u_req = self.u = u = u_req
            self.w = w + i
            self.k += 1
            return u
        u = self._shape(u_req)
        mode = self._mode
        if mode == 0 or u == u_req:  # "none", or nothing limited
            self.w = w + i
        elif mode == 1:  # clamping: integrate only when it drives u back inside
            if (u_req > u and i > 0.0) or (u_req < u and i < 0.0):
                self.flags |= FLAG_ANTIWINDUP
            else:
                self.w = w + i
        else:  # back-calculation (tracking corrects again in track())
            self.w = w + i + self._tkb * (u - u_req)
            self.flags |= FLAG_ANTIWINDUP
        self.k += 1
        return u

    def track(self, u_applied: float) -> None:
        """Tracking anti-windup: the actuator value actually applied for the last output.

        Only in ``antiwindup="tracking"``, once per period after :meth:`step`: replaces the
        step's correction Ts·Kb·(u − u_req) by Ts·Kb·(u_applied − u_req), so the
        integrator follows what the actuator really produced (e.g. the force-limited
        command F/K0, or the value a CAN node echoes). Non-finite values are ignored.
        """
        if self._mode != 3 or self._tracked or self.flags & FLAG_HELD:
            return
        if not math.isfinite(u_applied):
            return
        self._tracked = True
        delta = u_applied - self.u
        if delta != 0.0:
            self.w += self._tkb * delta
        if u_applied != self.u_req:
            self.flags |= FLAG_ANTIWINDUP

    # ---- state management ---------------------------------------------------------
    def reset(self, w: float = 0.0) -> None:
        """Integrator to ``w`` (V), last output to u_safe, flags cleared."""
        if not math.isfinite(w):
            raise ControlConfigError(f"reset value w must be finite, got {w!r}")
        self.w = float(w)
        self.u = self.u_req = self.u_safe
        self.flags = 0

    def initialize(self, x: Sequence[float], u_now: float,
                   ref: Sequence[float] | None = None) -> float:
        """Bumpless start: choose w so that the first output for state x equals u_now.

        Returns the integrator value set, w = u_now − Kp·(x − r); ``u`` becomes u_now so
        a rate limit starts from the actuator's present value.
        """
        r = ref if ref is not None else (0.0,) * self.n
        p = math.fsum(kp * (xi - ri) for kp, xi, ri in zip(self.Kp, x, r, strict=True))
        w = float(u_now) - p
        if not math.isfinite(w):
            raise ControlConfigError("bumpless initialisation needs a finite state and u_now")
        self.w = w
        self.u = self.u_req = float(u_now)
        self.flags = 0
        return w

    def snapshot(self) -> BlockState:
        """The block's whole mutable state, for :meth:`restore`."""
        return BlockState(self.w, self.u, self.u_req, self.flags, self.k, self._tracked)

    def restore(self, state: BlockState) -> None:
        """Continue from ``state`` (:meth:`snapshot`, or where a twin of this block left
        it, such as the native loop): the steps that follow are the ones that followed the
        snapshot, bit for bit."""
        self.w, self.u, self.u_req = state.w, state.u, state.u_req
        self.flags, self.k, self._tracked = state.flags, state.k, state.tracked


class StateP(_OutputStage):
    """State feedback u = −K (x − r) (Ackermann, python-control's sign) as a block.

    Same limits, rate limit, hold/safe behaviour, flags and snapshot as :class:`StatePI`;
    there is no integrator, so ``w`` is always 0 and anti-windup does not apply.
    """

    antiwindup = "none"

    def __init__(
        self,
        K: Iterable[float],
        ts: float,
        *,
        u_min: float | None = None,
        u_max: float | None = None,
        rate_limit: float | None = None,
        on_fault: FaultOutput = "hold",
        u_safe: float = 0.0,
    ) -> None:
        k = _as_gains("K", K)
        super().__init__(len(k), ts, u_min, u_max, rate_limit, on_fault, u_safe)
        self.K = k
        self._negk = tuple(-v for v in k)
        self.w = 0.0

    @property
    def law(self) -> StepLaw:
        """The floats :meth:`step` computes with (see :class:`StepLaw`)."""
        return StepLaw(self._negk, (0.0,) * self.n, 0.0, "none", self._du)

    def step(self, x: Sequence[float], ref: Sequence[float] | None = None) -> float:
        """u_k = shape(−K·(x_k − r_k)); a non-finite state gives :meth:`hold`."""
        if ref is None and self.n == 6:
            x0, x1, x2, x3, x4, x5 = x
            a0, a1, a2, a3, a4, a5 = self._negk
            p = a0 * x0 + a1 * x1 + a2 * x2 + a3 * x3 + a4 * x4 + a5 * x5
        elif ref is None:
            p = 0.0
            for nk, xi in zip(self._negk, x, strict=True):
                p += nk * xi
        else:
            p = 0.0
            for nk, xi, ri in zip(self._negk, x, ref, strict=True):
                p += nk * (xi - ri)
        if not math.isfinite(p):
            return self.hold()
        u = self._shape(p)
        self.k += 1
        return u

    def track(self, u_applied: float) -> None:
        """No integrator: nothing to track (kept so every block has the same interface)."""

    def reset(self, w: float = 0.0) -> None:
        """Last output to u_safe, flags cleared (``w`` is accepted and ignored)."""
        self.u = self.u_req = self.u_safe
        self.flags = 0

    def initialize(self, x: Sequence[float], u_now: float,
                   ref: Sequence[float] | None = None) -> float:
        """Start the rate limit from the actuator's present value; returns 0 (no w)."""
        self.u = self.u_req = float(u_now)
        self.flags = 0
        return 0.0

    def snapshot(self) -> BlockState:
        """The block's whole mutable state (w = 0, not tracked), for :meth:`restore`."""
        return BlockState(0.0, self.u, self.u_req, self.flags, self.k)

    def restore(self, state: BlockState) -> None:
        """Continue from ``state`` (``w`` and ``tracked`` do not apply: there is no
        integrator)."""
        self.u, self.u_req, self.flags, self.k = state.u, state.u_req, state.flags, state.k
