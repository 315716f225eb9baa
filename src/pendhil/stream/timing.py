"""Timing samples (lateness, latency; s) in bounded memory: :class:`TimingSamples`.

Up to ``bound`` samples every value is kept and the percentiles are numpy's of the
values, as always. Past the bound the values go into a fixed-bin log histogram:
:data:`HIST_BINS` bins of ratio :data:`HIST_RATIO` = 1.01 from :data:`HIST_LO` = 0.1 µs
to 10 s (values below, zero or negative, count in the lowest bin; above, in the highest);
a percentile is then the geometric centre of its bin — within one bin (1 %) of the exact one
for values in the range. ``max``, the count and the counts above the ``thresholds``
stay exact; the last :data:`RECENT` values are kept for diagnoses.
"""

from __future__ import annotations

import math
from array import array
from collections import deque
from collections.abc import Iterable, Sequence

import numpy as np

HIST_LO = 1e-7
HIST_RATIO = 1.01
HIST_BINS = int(math.ceil(math.log(10.0 / HIST_LO) / math.log(HIST_RATIO))) + 1
RECENT = 64


class TimingSamples:
    """Append-only timing values (s); NaN values are ignored by every statistic."""

    def __init__(self, *, bound: int = 600_000, thresholds: Sequence[float] = ()) -> None:
        self.bound = int(bound)
        self.thresholds = tuple(float(v) for v in thresholds)
        self.above = dict.fromkeys(self.thresholds, 0)
        self.count = 0  # finite values
        self.max = -math.inf
        self._values: array[float] | None = array("d")  # 8 B per value
        self._hist: np.ndarray | None = None
        self._recent: deque[float] = deque(maxlen=RECENT)

    def append(self, v: float) -> None:
        """One value (s)."""
        self._recent.append(v)
        if not math.isfinite(v):
            return
        self.count += 1
        if v > self.max:
            self.max = v
        for th in self.thresholds:
            if v > th:
                self.above[th] += 1
        if self._values is not None:
            self._values.append(v)
            if len(self._values) > self.bound:
                self._to_histogram()
        else:
            assert self._hist is not None
            self._hist[_bin(v)] += 1

    def extend(self, values: Iterable[float]) -> None:
        for v in values:
            self.append(v)

    def __len__(self) -> int:
        return self.count

    @property
    def exact(self) -> bool:
        """True while every value is kept."""
        return self._values is not None

    def _to_histogram(self) -> None:
        assert self._values is not None
        a = np.frombuffer(self._values, dtype=float)
        self._hist = np.bincount(_bins(a), minlength=HIST_BINS).astype(np.int64)
        self._values = None

    def recent(self, n: int) -> list[float]:
        """The last ``n`` values (n ≤ :data:`RECENT`), NaN included."""
        return list(self._recent)[-n:] if n > 0 else []

    def values(self) -> np.ndarray:
        """Every value while :attr:`exact` (else raises ValueError)."""
        if self._values is None:
            raise ValueError("past the bound only a histogram of the values is kept")
        return np.array(self._values, dtype=float)

    def percentiles_us(self, keys: Sequence[str]) -> dict[str, float | None]:
        """``"p50"``, ``"p99"`` … and ``"max"`` in µs (None for every key without a
        value): exact while :attr:`exact`, from the histogram past the bound."""
        out: dict[str, float | None] = {}
        a = self.values() * 1e6 if self._values is not None else None
        for k in keys:
            if self.count == 0:
                out[k] = None
            elif k == "max":
                out[k] = float(a.max()) if a is not None else self.max * 1e6
            elif a is not None:
                out[k] = float(np.percentile(a, float(k[1:])))
            else:
                out[k] = self._hist_percentile(float(k[1:])) * 1e6
        return out

    def _hist_percentile(self, q: float) -> float:
        assert self._hist is not None
        cum = np.cumsum(self._hist)
        rank = q / 100.0 * (cum[-1] - 1)
        b = int(np.searchsorted(cum, rank + 1, "left"))
        b = min(b, HIST_BINS - 1)
        return min(HIST_LO * HIST_RATIO ** (b + 0.5), self.max)


def _bins(a: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.floor(np.log(np.maximum(a, HIST_LO) / HIST_LO) / math.log(HIST_RATIO))
    bins: np.ndarray = np.clip(b, 0, HIST_BINS - 1).astype(np.int64)
    return bins


def _bin(v: float) -> int:
    if v <= HIST_LO:
        return 0
    return min(int(math.log(v / HIST_LO) / math.log(HIST_RATIO)), HIST_BINS - 1)
