"""Pure-numpy reference of the plant FMU's nonlinear model (fmu/README.md), for tests.

The same right-hand side as ``fmu/PneumaticPendulum/model.c``, written again in Python from the
equations (not translated line by line), and integrated with scipy's ``solve_ivp`` with
the same hybrid modes (stick / slip, end stops, force limit) switched at located events.
It is slow and exists to check the FMU; simulations use the FMU.

States s = [x, ẋ, θ, θ̇, F, Ḟ] (eq. 22; m, m/s, rad from upright, rad/s, N, N/s), θ > 0
when the rod's top leans towards +x. Inputs u (V, relative to the valve neutral, clipped
to ±u_max), F_dist (N on the slider, +x), tau_dist (N·m on the rod, +θ).

Uniform rod of mass m_p and length 2L on a pivot on the slider (mass m_s); J_pivot =
(4/3) m_p L². Lagrange's equations, solved for ẍ and θ̈ in the structure of eq. (23):

    ẍ = [F_a − F_fr + F_dist + m_p L θ̇² sinθ − (3/(4L)) cosθ (m_p g L sinθ + τ)] / m_eff
    m_eff = m_s + m_p (1 − ¾ cos²θ)
    θ̈ = [(3g/4L) sinθ + 3τ/(4 m_p L²) − 3cosθ/(4L M) Q_p] / (1 − ¾ (m_p/M) cos²θ)
    Q_p = F_p − F_fr + F_dist + m_p L θ̇² sinθ,   M = m_s + m_p
    F̈ = −Ω0² F − 2ζΩ0 Ḟ + K0 Ω0² sat(u),  |F| ≤ A_p (p_s − p_0)

with F_a = F + T_D Ḟ and F_p = F (``td_coupling="cart"``, the paper) or F_p = F_a
(``"consistent"``). While the slider is stuck (ẍ held at 0 by the rail) the rod follows
its own equation θ̈ = 3 (m_p g L sinθ + τ − m_p L cosθ ẍ) / (4 m_p L²) in both couplings.
Eq. (23) as printed has −m_p L θ̇² sinθ in the cart equation (sign slip) and θ̇² sinθ
without m_p L in the pendulum equation; the linearisation at the origin with F_fr = b ẋ
is eq. (24) either way.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from pendhil.plant import PendulumParams

Inputs = Callable[[float], tuple[float, float, float]]
Vector = Sequence[float] | NDArray[np.float64]

#: Event indicator bits, as in the FMU (slider stick/slip, end stop, force limit).
EV_SLIDER, EV_STOP, EV_FORCE = 1, 2, 4


@dataclass(frozen=True)
class Modes:
    """Discrete state of the hybrid model.

    stuck        the slider is at rest (static friction and/or an end stop holds it)
    direction    sliding direction ±1 while not stuck (sign of the Coulomb term)
    end_stop     +1 / −1 resting against the stop at +stroke / −stroke, else 0
    force_limit  +1 / −1 while F is held at ±A_p (p_s − p_0), else 0
    """

    stuck: bool = False
    direction: int = 1
    end_stop: int = 0
    force_limit: int = 0


def _hold_range(p: PendulumParams, m: Modes) -> tuple[float, float]:
    fs = p.F_s if p.friction == "stribeck" else 0.0
    lo, hi = -fs, fs
    if m.end_stop > 0:
        hi = math.inf
    if m.end_stop < 0:
        lo = -math.inf
    return lo, hi


def _leave_dir(p: PendulumParams, m: Modes, N_x: float) -> int:
    """0 while the rail holds the stuck slider against N_x, else the way it moves off.

    Mid-stroke the hold band is the open interval (−F_s, F_s); against a stop the
    pull-away limit counts as leaving only when there is static friction."""
    lo, hi = _hold_range(p, m)
    if m.end_stop > 0:
        return -1 if (N_x <= lo if lo < 0.0 else N_x < lo) else 0
    if m.end_stop < 0:
        return 1 if (N_x >= hi if hi > 0.0 else N_x > hi) else 0
    if N_x >= hi:
        return 1
    if N_x <= lo:
        return -1
    return 0


def _slip_friction(p: PendulumParams, m: Modes, v: float) -> float:
    if p.friction == "stribeck":
        sv = m.direction * v
        w = (sv / p.v_s) ** p.delta if sv > 0.0 else 0.0
        return m.direction * (p.F_c + (p.F_s - p.F_c) * math.exp(-w)) + p.b * v
    if p.friction == "viscous":
        return p.b * v
    return 0.0


@dataclass(frozen=True)
class Evaluation:
    """Right-hand side and the forces behind it at one state."""

    dx: NDArray[np.float64]
    N_x: float     # force the rail must supply to hold the slider at rest, N
    F_fr: float    # friction, N (opposes +x motion)
    F_wall: float  # end-stop reaction, N
    a_F: float     # unconstrained F̈ of the force model, N/s²


def evaluate(s: Vector, p: PendulumParams, modes: Modes,
             u: float = 0.0, F_dist: float = 0.0, tau_dist: float = 0.0) -> Evaluation:
    """The right-hand side ds/dt for state ``s`` in ``modes`` with inputs held."""
    x, v, th, w, F, Fd = (float(c) for c in s)
    del x
    sn, cs = math.sin(th), math.cos(th)
    M = p.m_s + p.m_p
    ue = min(max(u, -p.u_max), p.u_max)
    a_F = -p.Omega_0**2 * F - 2.0 * p.zeta * p.Omega_0 * Fd + p.K_0 * p.Omega_0**2 * ue
    ddF = a_F
    if modes.force_limit > 0:
        ddF = min(a_F, 0.0)
    elif modes.force_limit < 0:
        ddF = max(a_F, 0.0)
    # the force that acts on the slider, limited like F by what the supply can make
    F_a = min(max(F + p.T_D * Fd, -p.force_limit), p.force_limit)
    F_p = F_a if p.td_coupling == "consistent" else F
    centrifugal = p.m_p * p.L * w * w * sn
    torque = p.m_p * p.g * p.L * sn + tau_dist
    N_x = F_a + F_dist + centrifugal - 0.75 * cs * torque / p.L
    m_eff = p.m_s + p.m_p * (1.0 - 0.75 * cs * cs)
    if modes.stuck:
        lo, hi = _hold_range(p, modes)
        rail = min(max(N_x, lo), hi)
        wall = 0.0
        if (modes.end_stop > 0 and rail > 0.0) or (modes.end_stop < 0 and rail < 0.0):
            wall = rail
        fr = rail - wall
    else:
        fr = _slip_friction(p, modes, v)
        wall = 0.0
        rail = fr
    ddx = (N_x - rail) / m_eff
    if modes.stuck:  # the rod on a (nearly) held pivot: its own Lagrange equation
        ddth = 0.75 * (torque - p.m_p * p.L * cs * ddx) / (p.m_p * p.L**2)
        return Evaluation(dx=np.array([v, ddx, w, ddth, Fd, ddF]), N_x=N_x, F_fr=fr,
                          F_wall=wall, a_F=a_F)
    ddth = ((0.75 * p.g / p.L) * sn + 0.75 * tau_dist / (p.m_p * p.L**2)
            - 0.75 * cs / (p.L * M) * (F_p + F_dist + centrifugal - rail)) \
        / (1.0 - 0.75 * p.m_p / M * cs * cs)
    dx = np.array([v, ddx, w, ddth, Fd, ddF])
    return Evaluation(dx=dx, N_x=N_x, F_fr=fr, F_wall=wall, a_F=a_F)


def derivatives(s: Vector, u: float = 0.0, params: PendulumParams | None = None,
                *, F_dist: float = 0.0, tau_dist: float = 0.0,
                modes: Modes | None = None) -> NDArray[np.float64]:
    """ds/dt. Without ``modes``: sliding (not stuck) in the direction of ẋ, force free —
    the smooth branch that eq. (24) linearises."""
    p = params if params is not None else PendulumParams()
    m = modes if modes is not None else Modes(direction=1 if s[1] >= 0.0 else -1)
    return evaluate(s, p, m, u, F_dist, tau_dist).dx


def indicators(s: Vector, p: PendulumParams, modes: Modes, u: float = 0.0,
               F_dist: float = 0.0, tau_dist: float = 0.0) -> NDArray[np.float64]:
    """The three event indicators, > 0 while ``modes`` remain valid."""
    e = evaluate(s, p, modes, u, F_dist, tau_dist)
    if modes.stuck:
        lo, hi = _hold_range(p, modes)
        z0 = min(e.N_x - lo, hi - e.N_x)
    elif p.friction == "stribeck":
        z0 = modes.direction * float(s[1])
    else:
        z0 = 1.0
    z1 = 1.0 if modes.end_stop else p.stroke - abs(float(s[0]))
    z2 = modes.force_limit * e.a_F if modes.force_limit else p.force_limit - abs(float(s[4]))
    return np.array([z0, z1, z2])


def update_modes(state: Vector, p: PendulumParams, modes: Modes, u: float = 0.0,
                 F_dist: float = 0.0, tau_dist: float = 0.0,
                 forced: int = 0) -> tuple[NDArray[np.float64], Modes]:
    """Event iteration: the modes valid at ``s`` (and the state after impacts / resets).

    ``forced`` (EV_* bits) names indicators whose root was just located; their transition
    is taken even if round-off left the state a hair short of it.
    """
    s = np.array(state, dtype=float)
    m = modes
    F_max = p.force_limit
    released = False
    for _ in range(10):
        changed = False
        e = evaluate(s, p, m, u, F_dist, tau_dist)
        if not m.end_stop and (forced & EV_STOP or abs(s[0]) >= p.stroke):
            side = 1 if s[0] > 0.0 else -1
            at = replace(m, stuck=True, end_stop=side)
            if (side * s[1] > 0.0 or forced & EV_STOP
                    or (s[1] == 0.0 and not released and _leave_dir(p, at, e.N_x) == 0)):
                # inelastic impact; the rod's angular momentum about the pivot is kept
                s[0] = side * p.stroke
                s[3] += 0.75 * math.cos(s[2]) / p.L * s[1]
                s[1] = 0.0
                m = at
            else:  # moving (or about to move) back inwards: stay just inside
                s[0] = side * p.stroke * (1.0 - 1e-12)
            changed = True
        elif m.stuck:
            d = _leave_dir(p, m, e.N_x)
            if d == 0 and forced & EV_SLIDER:
                d = 1 if e.N_x >= 0.0 else -1
            if d != 0:
                if m.end_stop:
                    d = -m.end_stop
                m = replace(m, stuck=False, end_stop=0, direction=d)
                released = True  # do not re-stick in this event iteration
                changed = True
        elif (p.friction == "stribeck" and not released
              and (forced & EV_SLIDER or m.direction * s[1] <= 0.0)):
            v0, d0 = s[1], m.direction
            s[1] = 0.0
            if abs(e.N_x) < p.F_s:  # held strictly inside the static band
                m = replace(m, stuck=True)
                changed = True
            else:
                m = replace(m, direction=1 if e.N_x > 0.0 else -1)
                changed = m.direction != d0 or v0 != 0.0
        if not m.force_limit and (forced & EV_FORCE or abs(s[4]) >= F_max):
            side = 1 if s[4] > 0.0 else -1
            s[4] = side * F_max
            if side * s[5] > 0.0:
                s[5] = 0.0
            e = evaluate(s, p, m, u, F_dist, tau_dist)
            if side * e.a_F > 0.0:
                m = replace(m, force_limit=side)
            else:
                s[4] = side * F_max * (1.0 - 1e-12)
            changed = True
        elif m.force_limit and (forced & EV_FORCE or m.force_limit * e.a_F <= 0.0):
            m = replace(m, force_limit=0)
            s[4] *= 1.0 - 1e-12
            changed = True
        forced = 0
        if not changed:
            break
    return s, m


def initial_modes(state: Vector, p: PendulumParams, u: float = 0.0, F_dist: float = 0.0,
                  tau_dist: float = 0.0) -> tuple[NDArray[np.float64], Modes]:
    """Modes at the start: stuck if at rest (Stribeck friction) or against a stop."""
    s = np.array(state, dtype=float)
    m = Modes(direction=1 if s[1] >= 0.0 else -1)
    if abs(s[0]) >= p.stroke:
        side = 1 if s[0] > 0 else -1
        if side * s[1] >= 0.0:
            s[0], s[1] = side * p.stroke, 0.0
            m = replace(m, stuck=True, end_stop=side)
    elif s[1] == 0.0 and p.friction == "stribeck":
        m = replace(m, stuck=True)
    if abs(s[4]) >= p.force_limit:
        side = 1 if s[4] > 0 else -1
        s[4] = side * p.force_limit
        if side * s[5] > 0.0:
            s[5] = 0.0
        m = replace(m, force_limit=side)
    return update_modes(s, p, m, u, F_dist, tau_dist)


@dataclass
class Trajectory:
    """Result of :func:`simulate`: states X (N×6) at times t, and the mode switches."""

    t: NDArray[np.float64]
    X: NDArray[np.float64]
    events: list[tuple[float, Modes]] = field(default_factory=list)


def simulate(x0: Vector, t_eval: Vector, params: PendulumParams | None = None,
             inputs: Inputs | None = None, breaks: Sequence[float] = (),
             rtol: float = 1e-10, atol: float = 1e-12) -> Trajectory:
    """Integrate the hybrid model from ``x0`` and sample it at ``t_eval`` (increasing).

    ``inputs(t) -> (u, F_dist, tau_dist)`` is piecewise constant with changes only at
    ``breaks`` (and at the points of ``t_eval`` if it is a zero-order hold of samples).
    Between breaks, scipy's DOP853 integrates one mode at a time; a terminal event ends
    a segment at the root of an indicator, the mode switch is applied and integration
    resumes.
    """
    p = params if params is not None else PendulumParams()
    times = np.asarray(t_eval, dtype=float)
    inp: Inputs = inputs if inputs is not None else (lambda t: (0.0, 0.0, 0.0))
    t0, t_end = float(times[0]), float(times[-1])
    cuts = sorted({t0, t_end, *(float(b) for b in breaks if t0 < b < t_end)})
    X = np.full((times.size, 6), np.nan)
    u0 = inp(t0)
    s, modes = initial_modes(x0, p, *u0)
    events: list[tuple[float, Modes]] = [(t0, modes)]
    t = t0
    for seg_end in cuts[1:]:
        u = inp(t)
        s, new = update_modes(s, p, modes, *u)
        if new != modes:
            events.append((t, new))
        modes = new
        while t < seg_end:
            m = modes

            def fun(_t: float, y: NDArray[np.float64], m: Modes = m,
                    u: tuple[float, float, float] = u) -> NDArray[np.float64]:
                return evaluate(y, p, m, *u).dx

            z_start = indicators(s, p, m, *u)
            evs = []
            for k in range(3):
                def ev(_t: float, y: NDArray[np.float64], k: int = k, m: Modes = m,
                       u: tuple[float, float, float] = u) -> float:
                    return float(indicators(y, p, m, *u)[k])
                ev.terminal = True  # type: ignore[attr-defined]
                ev.direction = -1  # type: ignore[attr-defined]
                evs.append(ev if z_start[k] > 0.0 else None)
            active = [e for e in evs if e is not None]
            mask = (times >= t) & (times <= seg_end)
            sol = solve_ivp(fun, (t, seg_end), s, method="DOP853", rtol=rtol, atol=atol,
                            events=active, dense_output=True)
            if sol.status < 0:
                raise RuntimeError(f"reference integration failed at t={t}: {sol.message}")
            t_stop = float(sol.t[-1])
            inside = mask & (times <= t_stop)
            if inside.any():
                X[inside] = sol.sol(times[inside]).T
            s = np.array(sol.y[:, -1])
            if sol.status == 1:  # an event ended the segment
                fired = 0
                t_first = math.inf
                j = 0
                for k in range(3):
                    if evs[k] is None:
                        continue
                    te = sol.t_events[j]
                    if len(te) and te[0] <= t_first:
                        if te[0] < t_first:
                            fired = 0
                        t_first = float(te[0])
                        fired |= 1 << k
                    j += 1
                s, modes = update_modes(s, p, m, *u, forced=fired)
                events.append((t_stop, modes))
                at = np.isclose(times, t_stop, rtol=0, atol=1e-15) & mask
                X[at] = s
            t = t_stop
    return Trajectory(t=times, X=X, events=events)
