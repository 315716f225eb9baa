"""The settling criterion of :func:`pendhil.metrics.settling`, fed chunk by chunk.

Exact, compared with the array form on the same samples: the peak deviation e_pk, the
overshoot, the final value (the reference: a streaming settling needs one), and — when
the recent samples handed to :meth:`StreamSettle.result` cover the final window W — the
residual and the band. Approximate: the time of the last sample outside the band. Every
sample's |e| is put in a fixed log bin (ratio :data:`BIN_RATIO` = 1.01, from
:data:`BIN_LO` = 1e-12 up), keeping per bin only the latest sample's time and its
successor's; the last exceedance is the latest sample of the bins from the band's bin
up, so a sample up to 1 % *below* the band may count as outside it: the settling time
is then the same or later (conservative), never earlier.
"""

from __future__ import annotations

import math

import numpy as np

from ..metrics import FINAL_WINDOW, NOISE_CAP, NOISE_K, SETTLE_FRACTION, STEADY_WINDOW

BIN_LO = 1e-12
BIN_RATIO = 1.01
_LOG_R = math.log(BIN_RATIO)
_NB = int(math.ceil(math.log(1e6 / BIN_LO) / _LOG_R)) + 1


def _bins(a: np.ndarray) -> np.ndarray:
    bins: np.ndarray = np.minimum((np.log(a / BIN_LO) / _LOG_R).astype(np.int64), _NB - 1)
    return bins


class StreamSettle:
    """One signal on one segment: feed samples with :meth:`add` in time order, then
    :meth:`result` once (memory: two arrays of a few thousand bins, whatever the length)."""

    def __init__(self, tol: float, reference: float) -> None:
        self.tol = tol
        self.ref = reference
        self.d = -math.inf  # |e_pk|
        self.e_pk = math.nan
        self.after_max = -math.inf  # max / min of e from the peak on
        self.after_min = math.inf
        self.last_t = np.full(_NB, -np.inf)
        self.next_t = np.full(_NB, -np.inf)
        self._pending: tuple[float, float] | None = None  # latest (t, e), successor unknown

    def add(self, t: np.ndarray, s: np.ndarray) -> None:
        """Samples ``s`` at times ``t`` (after every earlier one)."""
        if len(t) == 0:
            return
        e = s - self.ref
        a = np.abs(e)
        k = int(np.argmax(a))
        if a[k] > self.d or (math.isnan(a[k]) and not math.isnan(self.d)):
            self.d, self.e_pk = float(a[k]), float(e[k])
            self.after_max, self.after_min = float(np.max(e[k:])), float(np.min(e[k:]))
        else:
            self.after_max = max(self.after_max, float(np.max(e)))
            self.after_min = min(self.after_min, float(np.min(e)))
        if self._pending is not None:
            tt = np.concatenate(([self._pending[0]], t))
            ee = np.concatenate(([self._pending[1]], e))
        else:
            tt, ee = t, e
        self._bin(tt[:-1], ee[:-1], tt[1:])
        self._pending = (float(tt[-1]), float(ee[-1]))

    def _bin(self, t: np.ndarray, e: np.ndarray, succ: np.ndarray) -> None:
        a = np.abs(e)
        ok = a >= BIN_LO
        if ok.any():
            b = _bins(a[ok])
            np.maximum.at(self.last_t, b, t[ok])
            np.maximum.at(self.next_t, b, succ[ok])

    def result(self, t0: float, t1: float, win_t: np.ndarray,
               win_s: np.ndarray) -> dict[str, float]:
        """The :func:`pendhil.metrics.settling` keys for the segment [t0, t1]; ``win_t``,
        ``win_s``: its most recent samples (at least one; exact residual when they cover
        the final window)."""
        if self._pending is not None:
            self._bin(np.array([self._pending[0]]), np.array([self._pending[1]]),
                      np.array([np.inf]))
            self._pending = None
        span = t1 - t0
        w = min(max(FINAL_WINDOW * span, STEADY_WINDOW), 0.5 * span)
        tail = win_t >= t1 - w
        if not tail.any():
            tail[-1] = True
        e_tail = win_s[tail] - self.ref
        resid = float(np.sqrt(np.mean(e_tail ** 2)))
        d, tol = self.d, self.tol
        band = max(SETTLE_FRACTION * d, NOISE_K * resid, tol)
        if d <= tol:
            ts = 0.0
        elif NOISE_K * resid > NOISE_CAP * d:
            ts = math.nan
        else:
            b = int(_bins(np.array([band]))[0])
            last = float(np.max(self.last_t[b:]))
            nxt = float(np.max(self.next_t[b:]))
            first_tail = float(win_t[tail][0])
            ts = math.nan if last >= first_tail or not math.isfinite(nxt) else nxt - t0
        if d > 0.0:
            beyond = -self.after_min if self.e_pk > 0 else self.after_max
            overshoot = max(0.0, beyond) / d
        else:
            overshoot = 0.0 if d == 0.0 else math.nan
        return {"settling_time": ts, "overshoot": overshoot, "peak": self.e_pk,
                "final": float(self.ref), "band": band, "residual": resid}
