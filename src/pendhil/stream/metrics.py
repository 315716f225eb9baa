""":func:`pendhil.metrics.response_metrics` computed chunk by chunk, in bounded memory.

:class:`StreamingMetrics` returns the same keys with the same definitions (module
docstring of :mod:`pendhil.metrics`). Compared with the array form on the same samples:

- exact: ``balanced``, ``fell_at``, the maxima, ``samples``, ``duration``,
  ``max_abs_du``, the tail (``residual_x``, amplitudes, limit cycle: the last
  :data:`WINDOW` s are kept), every segment's peak, overshoot and final value;
- equal to rounding (sums in another order, relative ~1e-12): the integrals
  (``iae_*``, ``ise_*``, ``control_effort``, ``rms_u``), ``rms_du``, ``u_std``,
  ``time_saturated``;
- the residual and band of a segment: exact while its final window W (5 % of the
  segment, ≥ 2 s) fits in the last :data:`WINDOW` = 30 s kept (segments up to 600 s);
  longer segments take the residual over the last 30 s;
- settling times: the same or later by the samples within 1 % below the band
  (:mod:`.settle`).

The reference must be a number (0: the regulator, what every run uses); a mean-final-
value reference needs the whole trace.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..loop import THETA_FALL
from ..metrics import (
    STROKE_TOL,
    TAIL_WINDOW,
    THETA_TOL,
    U_SAT_TOL,
    X_TOL,
    MetricsInputError,
    max_or_nan,
    tail_metrics,
)
from .settle import StreamSettle

#: s: the most recent samples kept (final windows, tail); at least TAIL_WINDOW
WINDOW = 30.0


class _Segment:
    def __init__(self, start: float, reference: float) -> None:
        self.start = start
        self.t0 = math.nan
        self.t1 = math.nan
        self.theta = StreamSettle(THETA_TOL, reference)
        self.x = StreamSettle(X_TOL, reference)


class StreamingMetrics:
    """Feed a run with :meth:`add` (chunks in time order), read :meth:`result` (any time).
    Keyword arguments: those of :func:`pendhil.metrics.response_metrics`."""

    def __init__(self, *, u_limit: float | None = None,
                 disturbance_times: Sequence[float] = (), theta_fall: float = THETA_FALL,
                 x_stroke: float | None = None, reference: float | None = 0.0,
                 window: float = WINDOW) -> None:
        if reference is None:
            raise MetricsInputError("streaming metrics need a numeric reference")
        self.u_limit, self.theta_fall, self.x_stroke = u_limit, theta_fall, x_stroke
        self.reference = float(reference)
        self.window = max(float(window), TAIL_WINDOW)
        self._starts = sorted(float(d) for d in disturbance_times)
        self.n = 0
        self.t_first = math.nan
        self._prev: tuple[float, float, float, float] | None = None  # t, x, θ, u
        self.sums = dict.fromkeys(("iae_theta", "ise_theta", "iae_x", "ise_x", "effort"), 0.0)
        self.time_sat = 0.0
        self._last_dt = math.nan
        self._last_sat = False
        self.max_th = self.max_x = self.max_u = math.nan
        self._last_fin_u: float | None = None
        self.du_n, self.du_ss, self.du_max = 0, 0.0, 0.0
        self.u_n, self.u_mean, self.u_m2 = 0, 0.0, 0.0
        self.fell_at = math.nan
        self._win: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._seg: _Segment | None = None
        self.segments: list[dict[str, Any]] = []

    # ---- feeding ---------------------------------------------------------------------
    def add(self, t: Any, X: Any, u: Any) -> None:
        """Samples: ``t`` (N, s, strictly increasing and after every earlier sample),
        ``X`` (N×6, eq. 22 order), ``u`` (N, V)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        X = np.asarray(X, dtype=float)
        u = np.asarray(u, dtype=float).reshape(-1)
        n = len(t)
        if X.ndim != 2 or X.shape[1] < 3 or X.shape[0] != n or len(u) != n:
            raise MetricsInputError(f"a chunk needs t (N), X (N×6), u (N); got {n}, "
                                    f"{X.shape}, {len(u)}")
        if n == 0:
            return
        p = self._prev
        tc = t if p is None else np.concatenate(([p[0]], t))
        if len(tc) > 1 and not np.all(np.diff(tc) > 0):
            raise MetricsInputError("t must be strictly increasing")
        x, th = X[:, 0], X[:, 2]
        if self.n == 0:
            self.t_first = float(t[0])
            self._starts = [s for s in self._starts if s > t[0]]
            self._seg = _Segment(float(t[0]), self.reference)
        self._fall(t, X, x, th)
        self._integrals(tc, x, th, u)
        self._control(u)
        self._segments(t, x, th)
        self.n += n
        self._prev = (float(t[-1]), float(x[-1]), float(th[-1]), float(u[-1]))

    def _fall(self, t: np.ndarray, X: np.ndarray, x: np.ndarray, th: np.ndarray) -> None:
        bad = np.abs(th) > self.theta_fall
        if self.x_stroke is not None:
            bad |= np.abs(x) >= self.x_stroke - STROKE_TOL
        bad |= ~np.all(np.isfinite(X[:, :6] if X.shape[1] >= 6 else X), axis=1)
        if math.isnan(self.fell_at) and bad.any():
            self.fell_at = float(t[int(np.argmax(bad))])
        self.max_th = float(np.fmax(self.max_th, np.fmax.reduce(np.abs(th))))
        self.max_x = float(np.fmax(self.max_x, np.fmax.reduce(np.abs(x))))

    def _integrals(self, tc: np.ndarray, x: np.ndarray, th: np.ndarray,
                   u: np.ndarray) -> None:
        p = self._prev

        def join(v: np.ndarray, i: int) -> np.ndarray:
            return v if p is None else np.concatenate(([p[i]], v))

        xc, thc, uc = join(x, 1), join(th, 2), join(u, 3)
        dt = np.diff(tc)
        s = self.sums
        for key, y in (("iae_theta", np.abs(thc)), ("ise_theta", thc * thc),
                       ("iae_x", np.abs(xc)), ("ise_x", xc * xc), ("effort", uc * uc)):
            if len(dt):
                s[key] += float(np.sum(0.5 * (y[1:] + y[:-1]) * dt))
        if self.u_limit is not None:
            sat = np.isfinite(uc) & (np.abs(uc) >= abs(self.u_limit) - U_SAT_TOL)
            if len(dt):
                self.time_sat += float(np.sum(dt[sat[:-1]]))
            self._last_sat = bool(sat[-1])
        if len(dt):
            self._last_dt = float(dt[-1])

    def _control(self, u: np.ndarray) -> None:
        uf = u[np.isfinite(u)]
        if len(uf) == 0:
            return
        self.max_u = float(np.fmax(self.max_u, np.max(np.abs(uf))))
        ud = uf if self._last_fin_u is None else np.concatenate(([self._last_fin_u], uf))
        du = np.diff(ud)
        if len(du):
            self.du_n += len(du)
            self.du_ss += float(np.sum(du * du))
            self.du_max = max(self.du_max, float(np.max(np.abs(du))))
        self._last_fin_u = float(uf[-1])
        nb, mb = len(uf), float(np.mean(uf))
        m2b = float(np.sum((uf - mb) ** 2))
        na, tot = self.u_n, self.u_n + nb
        delta = mb - self.u_mean
        self.u_mean += delta * nb / tot
        self.u_m2 += m2b + delta * delta * na * nb / tot
        self.u_n = tot

    def _segments(self, t: np.ndarray, x: np.ndarray, th: np.ndarray) -> None:
        i = 0
        while True:
            seg = self._seg
            assert seg is not None
            end = np.searchsorted(t, self._starts[0], "left") if self._starts else len(t)
            if end > i:
                if math.isnan(seg.t0):
                    seg.t0 = float(t[i])
                seg.t1 = float(t[end - 1])
                seg.theta.add(t[i:end], th[i:end])
                seg.x.add(t[i:end], x[i:end])
                self._window(t[i:end], x[i:end], th[i:end])
            if end >= len(t):
                return
            self._close(seg)
            self._seg = _Segment(self._starts.pop(0), self.reference)
            i = int(end)

    def _window(self, t: np.ndarray, x: np.ndarray, th: np.ndarray) -> None:
        self._win.append((t.copy(), x.copy(), th.copy()))
        keep_from = float(t[-1]) - self.window
        while len(self._win) > 1 and self._win[0][0][-1] < keep_from:
            self._win.pop(0)

    def _recent(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self._win:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        t, x, th = (np.concatenate([w[i] for w in self._win]) for i in range(3))
        return t, x, th

    def _close(self, seg: _Segment) -> None:
        if math.isnan(seg.t0):
            return  # no sample in the segment
        t, x, th = self._recent()
        sel = (t >= seg.t0) & (t <= seg.t1)
        d: dict[str, Any] = {
            "start": seg.start, "end": seg.t1,
            "theta": seg.theta.result(seg.t0, seg.t1, t[sel], th[sel]),
            "x": seg.x.result(seg.t0, seg.t1, t[sel], x[sel])}
        self.segments.append(d)

    # ---- the result ------------------------------------------------------------------
    def result(self) -> dict[str, Any]:
        """The :func:`pendhil.metrics.response_metrics` dict of everything fed so far
        (the current segment is measured as if the run ended now)."""
        if self.n == 0 or self._prev is None or self._seg is None:
            raise MetricsInputError("no samples: the response is empty")
        segments = list(self.segments)
        done = self.segments
        self.segments = []
        self._close(_copy_segment(self._seg))
        segments += self.segments
        self.segments = done
        fell = not math.isnan(self.fell_at)
        if fell:
            for seg in segments:
                for key in ("theta", "x"):
                    seg[key]["settling_time"] = math.nan
                    seg[key]["overshoot"] = math.nan
        time_sat = 0.0
        if self.u_limit is not None:
            time_sat = self.time_sat + (self._last_dt if self._last_sat and self.n > 1
                                        else 0.0)
        duration = self._prev[0] - self.t_first
        effort = self.sums["effort"]
        t, x, th = self._recent()
        tail_m = tail_metrics(t, x, th)
        return {
            "balanced": not fell, "fell_at": self.fell_at,
            "max_abs_theta": self.max_th, "max_abs_x": self.max_x,
            "max_abs_u": self.max_u,
            "settling_time": max_or_nan([s["theta"]["settling_time"] for s in segments]),
            "overshoot": max_or_nan([s["theta"]["overshoot"] for s in segments]),
            "settling_time_x": max_or_nan([s["x"]["settling_time"] for s in segments]),
            "overshoot_x": max_or_nan([s["x"]["overshoot"] for s in segments]),
            "residual_x": tail_m["residual_x"], "x_amplitude": tail_m["x_amplitude"],
            "theta_amplitude": tail_m["theta_amplitude"],
            "limit_cycle": tail_m["limit_cycle"],
            "limit_cycle_period": tail_m["limit_cycle_period"],
            "iae_theta": self.sums["iae_theta"], "ise_theta": self.sums["ise_theta"],
            "iae_x": self.sums["iae_x"], "ise_x": self.sums["ise_x"],
            "control_effort": effort,
            "rms_u": math.sqrt(effort / duration) if duration > 0 else math.nan,
            "rms_du": math.sqrt(self.du_ss / self.du_n) if self.du_n else math.nan,
            "max_abs_du": self.du_max if self.du_n else math.nan,
            "u_std": math.sqrt(self.u_m2 / self.u_n) if self.u_n else math.nan,
            "time_saturated": time_sat, "duration": duration, "samples": self.n,
            "segments": segments,
        }


def _copy_segment(seg: _Segment) -> _Segment:
    """A copy whose settling state can be closed without closing the original."""
    return copy.deepcopy(seg)
