"""Response metrics on arrays: the ONE implementation used by ``pendhil sim`` and ``analyze``.

Signals are sampled (not continuous): ``t`` strictly increasing seconds, ``X`` an N×6 array
in the state order of eq. (22), ``X = [x, ẋ, θ, θ̇, F, Ḟ]`` (m, m/s, rad, rad/s, N, N/s), and
``u`` the valve command in volts relative to neutral (u = Kp x + KI ∫x). Integrals use the
trapezoidal rule; times at which a sample-and-hold signal is in a state (saturation) use the
zero-order hold: sample k holds for ``t[k+1] − t[k]`` (the last sample for the period before).

Segments
    The run is cut into *segments* at ``t[0]`` and at each disturbance time (times outside
    the run are ignored): the response to the initial condition, then the response to each
    disturbance, each ending where the next begins (or at the end of the run).

Settling criterion (precisely)
    For a signal s on a segment [t0, t1], the *final window* W is the last
    ``max(FINAL_WINDOW · (t1 − t0), STEADY_WINDOW)`` = max(5 %, 2 s) of the segment, but at
    most its second half. The *final value* s_f is the reference (``reference``, 0 for the
    regulator: x and θ must return to 0), or, with ``reference=None``, the mean of s over W
    (at least one sample); e = s − s_f. (Settling to the reference means a run still
    drifting away from 0 is not settled, however flat its tail.) The peak deviation e_pk is
    the sample of e with the largest |e|, D = |e_pk|. The *residual* r is the RMS of e over
    W: what is left when the response is over (sensor quantisation and noise fed back
    through the loop, ≈ 0.1 mrad in θ for the default scenario).

    The band is ``max(SETTLE_FRACTION · D, NOISE_K · r, tol)``: 2 % of the peak deviation
    (the textbook band), widened to ``NOISE_K`` = 6 times the residual when that is wider,
    with an absolute floor ``tol`` (``THETA_TOL`` = 1e-4 rad for θ, ``X_TOL`` = 1e-4 m for x).
    Why: a settling time is "the last time outside the band", so a band narrower than the
    steady residual measures the noise, not the response: every later noise peak restarts
    the clock and the figure grows with the run's length (8 s → 1.9 s, 120 s → 105 s with a
    bare 2 % band). Noise of RMS r stays inside ±6 r except about twice in 10⁹ samples if
    Gaussian (quantisation noise is bounded well inside), so once a response has settled no
    later sample leaves the band, and the settling time of a settled run does not depend on
    how long it ran. When the response is clean (r < 2 % of D / 6) this is exactly the 2 %
    settling time. The residual cannot tell noise from a slow mode still decaying inside W:
    a clean response that settles only just before W widens its own band (e.g. the paper's
    poles on a long viscous rail: 12 s runs give 5.58 s instead of the 2 % band's 5.78 s
    for θ); ``band`` and ``residual`` are reported with every settling time, and a longer
    run (or one ending later after the disturbance) gives the textbook 2 % figure.

    The settling time is ``t_s − t0`` where t_s is the time of the first sample after the
    last sample with ``|e| > band``; it is

    - 0 when ``D ≤ tol`` (a quiet signal never leaves its absolute tolerance);
    - NaN (JSON null: not settled) when ``NOISE_K · r > NOISE_CAP · D`` (``NOISE_CAP`` =
      10 %): the end of the segment is not quiet compared with its peak — a sustained
      oscillation, a drift, or a response buried in noise — so there is no settling to
      measure (a wider band would call an undamped oscillation "settled");
    - NaN when the last sample outside the band lies inside W (still moving at the end).
Overshoot
    After the peak deviation, the largest excursion to the *other* side of the final value,
    as a fraction of the peak: ``max(0, max_{t ≥ t_pk} −sign(e_pk)·e(t)) / D`` (0 when
    D = 0). For an initial-condition response this is the classic undershoot ratio; e.g. a
    damped oscillation e^{−σt}cos ωt has overshoot e^{−σπ/ω}.

Control increments
    ``rms_du`` = √mean((u[k+1] − u[k])²) (V per sample), ``max_abs_du`` its largest
    |Δu|, ``u_std`` the standard deviation of u (V), all over the whole run: a loop that
    "balances" with a chattering valve shows here (a smooth 1 kHz loop has rms_du of a few
    mV per step; full-scale chatter is ~1 V per step).

Saturation
    ``time_saturated``: zero-order-hold time with ``|u| ≥ u_limit − U_SAT_TOL``; the
    tolerance (1 mV) is at least one quantum of the valve command on the wire (0.2 mV in
    the DBC), so a quantised applied command at the limit counts as saturated in sim, HIL
    and ``analyze`` alike.

Limit cycle and residual position (the tail)
    The *tail* is the last ``TAIL_WINDOW`` = 2 s of the run (the whole run if shorter).
    ``x_amplitude`` / ``theta_amplitude`` are half the peak-to-peak of x / θ over the tail.
    ``residual_x`` is the mean of x over whole periods of the tail: from the first to the
    last upward crossing of x through its tail mean (the whole tail when x crosses fewer
    than twice), so it does not depend on where the window cuts an oscillation.
    ``limit_cycle`` is True when x or θ oscillates through at least two whole periods in
    the tail with an amplitude above 10× the settling floor (1 mm, 1 mrad) that does not
    decay (the second half of the tail keeps ≥ 70 % of the first half's amplitude);
    ``limit_cycle_period`` (s) is the mean period of x (NaN without a cycle).

Falling
    The pendulum *fell* at the first sample with ``|θ| > theta_fall`` (rad, default
    :data:`pendhil.loop.THETA_FALL`), or ``|x| ≥ x_stroke − 1e-6`` (m, when given: the
    slider reached its end stop; the FMU clamps x to exactly ±stroke), or a non-finite
    state. Everything is still computed over the whole run; the settling times and
    overshoots of a run that fell are NaN because no final value exists.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import PendhilError
from .loop import THETA_FALL

#: the textbook settling band: a fraction of the peak deviation
SETTLE_FRACTION = 0.02
#: the final window W: this fraction of the segment, at least STEADY_WINDOW s (≤ half of it)
FINAL_WINDOW = 0.05
#: s: shortest final window (the residual of the loops here wanders on a ~1 s scale;
#: the same length as TAIL_WINDOW)
STEADY_WINDOW = 2.0
#: the band is at least this many times the RMS residual over the final window
NOISE_K = 6.0
#: a residual band wider than this fraction of the peak deviation means "not settled"
NOISE_CAP = 0.1
THETA_TOL = 1e-4
X_TOL = 1e-4
#: V: |u| this close to the limit counts as saturated (≥ one wire quantum of u, 0.2 mV)
U_SAT_TOL = 1e-3
#: s: the end of the run over which limit cycles and the residual position are measured
TAIL_WINDOW = 2.0
#: m: |x| this close to the stroke counts as the end stop
STROKE_TOL = 1e-6


class MetricsInputError(PendhilError, ValueError):
    """The arrays handed to a metric do not have the shapes or values it needs."""


def _trapz(y: np.ndarray, t: np.ndarray, dt: np.ndarray | None = None) -> float:
    """∫ y dt by the trapezoidal rule; ``dt``: ``np.diff(t)`` when the caller has it."""
    if len(t) < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * (np.diff(t) if dt is None else dt)))


def _hold_dt(t: np.ndarray, dt: np.ndarray | None = None) -> np.ndarray:
    """Zero-order-hold duration of each sample (the last one repeats the previous step);
    ``dt``: ``np.diff(t)`` when the caller has it."""
    if len(t) < 2:
        return np.zeros(len(t))
    d = np.diff(t) if dt is None else dt
    return np.append(d, d[-1])


def settling(t: np.ndarray, s: np.ndarray, tol: float,
             reference: float | None = None) -> dict[str, float]:
    """Settling time, overshoot, peak and final value of ``s`` on one segment.

    Implements the settling criterion of the module docstring; ``t[0]`` is the segment
    start; ``reference`` the value s must settle to (None: its mean over the final window).
    Returns ``settling_time`` (s, NaN if not settled), ``overshoot`` (fraction of the peak
    deviation), ``peak`` (the signed peak deviation e_pk), ``final`` (s_f), ``band`` (the
    half-width of the settling band, same unit as s) and ``residual`` (r, the RMS of e over
    the final window). The settling time of a settled response does not depend on how long
    the segment runs on after it.
    """
    n = len(t)
    if n == 0:
        return {"settling_time": math.nan, "overshoot": math.nan, "peak": math.nan,
                "final": math.nan, "band": math.nan, "residual": math.nan}
    t0, t1 = float(t[0]), float(t[-1])
    span = t1 - t0
    w = min(max(FINAL_WINDOW * span, STEADY_WINDOW), 0.5 * span)
    tail = t >= t1 - w
    if not tail.any():
        tail[-1] = True
    s_f = float(np.mean(s[tail])) if reference is None else float(reference)
    e = s - s_f
    abs_e = np.abs(e)
    k_pk = int(np.argmax(abs_e))
    e_pk = float(e[k_pk])
    d = abs(e_pk)
    resid = float(np.sqrt(np.mean(e[tail] ** 2)))
    band = max(SETTLE_FRACTION * d, NOISE_K * resid, tol)
    if d <= tol:
        ts = 0.0
    elif NOISE_K * resid > NOISE_CAP * d:
        ts = math.nan
    else:
        out = np.flatnonzero(abs_e > band)
        last = int(out[-1])  # not empty: |e_pk| = d > band, since band ≤ max(0.1 d, tol)
        first_tail = int(np.argmax(tail))
        if last >= first_tail or last + 1 >= n:
            ts = math.nan
        else:
            ts = float(t[last + 1]) - t0
    if d > 0.0:
        beyond = -math.copysign(1.0, e_pk) * e[k_pk:]
        overshoot = max(0.0, float(np.max(beyond))) / d
    else:
        overshoot = 0.0
    return {"settling_time": ts, "overshoot": overshoot, "peak": e_pk, "final": s_f,
            "band": band, "residual": resid}


def max_or_nan(values: Sequence[float]) -> float:
    """The largest of ``values``; NaN when there are none or any is NaN (a segment that
    never settled makes the worst case unknown, not the largest of the rest)."""
    vals = list(values)
    if not vals:
        return math.nan
    if any(math.isnan(v) for v in vals):
        return math.nan
    return max(vals)


def response_metrics(
    t: Any,
    X: Any,
    u: Any,
    *,
    u_limit: float | None = None,
    disturbance_times: Sequence[float] = (),
    theta_fall: float = THETA_FALL,
    x_stroke: float | None = None,
    reference: float | None = 0.0,
) -> dict[str, Any]:
    """Metrics of one closed-loop response (see the module docstring for every definition).

    Stable keys (names never change; values are floats, NaN where undefined, or bool):

    - ``balanced`` (bool): never fell; ``fell_at`` (s, NaN when balanced)
    - ``max_abs_theta`` (rad), ``max_abs_x`` (m), ``max_abs_u`` (V)
    - ``settling_time`` / ``overshoot``: θ, worst (largest) over all segments, settling
      to ``reference`` (0: the regulator; None: each segment's own final mean)
    - ``settling_time_x`` / ``overshoot_x``: the same for x
    - ``residual_x`` (m): mean x over whole periods of the last 2 s (signed; the
      reference is 0); ``x_amplitude``, ``theta_amplitude`` (half peak-to-peak over the
      last 2 s), ``limit_cycle`` (bool), ``limit_cycle_period`` (s)
    - ``rms_du`` (V per sample), ``max_abs_du`` (V), ``u_std`` (V): control increments
    - ``iae_theta`` = ∫|θ|dt (rad·s), ``ise_theta`` = ∫θ²dt (rad²·s), ``iae_x``, ``ise_x``
    - ``control_effort`` = ∫u²dt (V²·s), ``rms_u`` (V)
    - ``time_saturated`` (s): zero-order-hold time with ``|u| ≥ u_limit − U_SAT_TOL``
      (0 without limit)
    - ``duration`` (s), ``samples``
    - ``segments``: one dict per segment with ``start``, ``end``, ``theta`` and ``x``
      (each the :func:`settling` result)
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    X = np.asarray(X, dtype=float)
    u = np.asarray(u, dtype=float).reshape(-1)
    n = len(t)
    if X.ndim != 2 or X.shape[1] < 3 or X.shape[0] != n:
        raise MetricsInputError(
            f"X must be N×6 in the state order of eq. (22) with N = len(t) = {n}; "
            f"got shape {X.shape}")
    if len(u) != n:
        raise MetricsInputError(f"u has {len(u)} samples, t has {n}")
    if n == 0:
        raise MetricsInputError("no samples: the response is empty")
    dt = np.diff(t)  # once: the checks, the hold times and every integral use it
    if n > 1 and not np.all(dt > 0):
        raise MetricsInputError("t must be strictly increasing")
    x, theta = X[:, 0], X[:, 2]
    abs_x, abs_theta = np.abs(x), np.abs(theta)

    bad = abs_theta > theta_fall
    if x_stroke is not None:
        bad |= abs_x >= x_stroke - STROKE_TOL
    for j in range(min(6, X.shape[1])):  # a row with a non-finite state; column by
        bad |= ~np.isfinite(X[:, j])      # column: a reduction over 6-wide rows is slow
    fell = bool(bad.any())
    fell_at = float(t[int(np.argmax(bad))]) if fell else math.nan

    starts = [float(t[0])] + sorted(
        float(d) for d in disturbance_times if t[0] < float(d) <= t[-1])
    segments: list[dict[str, Any]] = []
    for k, s0 in enumerate(starts):
        s1 = starts[k + 1] if k + 1 < len(starts) else math.inf
        # s0 <= t < s1: a slice, t being strictly increasing (checked above)
        i0 = int(np.searchsorted(t, s0, side="left"))
        i1 = int(np.searchsorted(t, s1, side="left")) if math.isfinite(s1) else n
        if i1 <= i0:
            continue
        ts_ = t[i0:i1]
        seg: dict[str, Any] = {"start": s0, "end": float(ts_[-1]),
               "theta": settling(ts_, theta[i0:i1], THETA_TOL, reference),
               "x": settling(ts_, x[i0:i1], X_TOL, reference)}
        if fell:
            for key in ("theta", "x"):
                seg[key]["settling_time"] = math.nan
                seg[key]["overshoot"] = math.nan
        segments.append(seg)

    finite = np.isfinite(u)
    abs_u = np.abs(u)
    hold = _hold_dt(t, dt)
    if u_limit is not None:
        sat = finite & (abs_u >= abs(u_limit) - U_SAT_TOL)
        time_sat = float(np.sum(hold[sat]))
    else:
        time_sat = 0.0
    duration = float(t[-1] - t[0])
    effort = _trapz(u * u, t, dt)
    du = np.diff(u[finite]) if finite.any() else np.zeros(0)
    # the samples tail_metrics keeps (t >= t[-1] - TAIL_WINDOW) are a slice of sorted t
    i_tail = int(np.searchsorted(t, t[-1] - TAIL_WINDOW, side="left"))
    tail_m = tail_metrics(t[i_tail:], x[i_tail:], theta[i_tail:])
    return {
        "balanced": not fell,
        "fell_at": fell_at,
        "max_abs_theta": float(np.nanmax(abs_theta)),
        "max_abs_x": float(np.nanmax(abs_x)),
        "max_abs_u": float(np.nanmax(abs_u)) if finite.any() else math.nan,
        "settling_time": max_or_nan([s["theta"]["settling_time"] for s in segments]),
        "overshoot": max_or_nan([s["theta"]["overshoot"] for s in segments]),
        "settling_time_x": max_or_nan([s["x"]["settling_time"] for s in segments]),
        "overshoot_x": max_or_nan([s["x"]["overshoot"] for s in segments]),
        "residual_x": tail_m["residual_x"],
        "x_amplitude": tail_m["x_amplitude"],
        "theta_amplitude": tail_m["theta_amplitude"],
        "limit_cycle": tail_m["limit_cycle"],
        "limit_cycle_period": tail_m["limit_cycle_period"],
        "iae_theta": _trapz(abs_theta, t, dt),
        "ise_theta": _trapz(theta * theta, t, dt),
        "iae_x": _trapz(abs_x, t, dt),
        "ise_x": _trapz(x * x, t, dt),
        "control_effort": effort,
        "rms_u": math.sqrt(effort / duration) if duration > 0 else math.nan,
        "rms_du": float(np.sqrt(np.mean(du * du))) if len(du) else math.nan,
        "max_abs_du": float(np.max(np.abs(du))) if len(du) else math.nan,
        "u_std": float(np.std(u[finite])) if finite.any() else math.nan,
        "time_saturated": time_sat,
        "duration": duration,
        "samples": n,
        "segments": segments,
    }


def _whole_periods(t: np.ndarray, s: np.ndarray) -> tuple[float, float, int]:
    """(mean over whole periods, mean period, number of periods) of s: between the first
    and last upward crossing of s through its mean (plain mean, NaN, 0 without two)."""
    m0 = float(np.mean(s))
    e = s - m0
    up = np.flatnonzero((e[:-1] < 0.0) & (e[1:] >= 0.0)) + 1
    if len(up) < 2:
        return m0, math.nan, 0
    a, b = int(up[0]), int(up[-1])
    return (float(np.mean(s[a:b])), float(t[b] - t[a]) / (len(up) - 1), len(up) - 1)


def tail_metrics(t: np.ndarray, x: np.ndarray, theta: np.ndarray,
                 window: float = TAIL_WINDOW) -> dict[str, Any]:
    """Residual position and limit cycle over the last ``window`` s (see the module doc)."""
    tail = t >= t[-1] - window
    tt, xt, tht = t[tail], x[tail], theta[tail]
    if len(tt) < 3 or not (np.all(np.isfinite(xt)) and np.all(np.isfinite(tht))):
        return {"residual_x": float(np.mean(xt)) if len(xt) else math.nan,
                "x_amplitude": math.nan, "theta_amplitude": math.nan,
                "limit_cycle": False, "limit_cycle_period": math.nan}
    res_x, period_x, n_x = _whole_periods(tt, xt)
    _, _, n_th = _whole_periods(tt, tht)
    amp_x = 0.5 * float(np.ptp(xt))
    amp_th = 0.5 * float(np.ptp(tht))
    half = len(tt) // 2

    def sustained(s: np.ndarray) -> bool:
        a1, a2 = float(np.ptp(s[:half])), float(np.ptp(s[half:]))
        return a1 > 0.0 and a2 >= 0.7 * a1

    cycle = ((n_x >= 2 and amp_x > 10 * X_TOL and sustained(xt))
             or (n_th >= 2 and amp_th > 10 * THETA_TOL and sustained(tht)))
    return {"residual_x": res_x, "x_amplitude": amp_x, "theta_amplitude": amp_th,
            "limit_cycle": bool(cycle),
            "limit_cycle_period": period_x if cycle else math.nan}


def percentiles(values: Any, qs: Sequence[float] = (50, 99, 99.9)) -> dict[str, float]:
    """``{"p50": …, "p99": …, "max": …}`` of finite ``values`` (NaN when empty)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    out: dict[str, float] = {}
    for q in qs:
        key = "p" + (f"{q:g}".replace(".", "_"))
        out[key] = float(np.percentile(v, q)) if len(v) else math.nan
    out["max"] = float(np.max(v)) if len(v) else math.nan
    return out
