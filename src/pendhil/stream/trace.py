"""The per-cycle arrays a run keeps, in bounded memory: :class:`BoundedTrace`.

Up to ``bound`` samples (:data:`EXACT_SAMPLES` = 600 000: 10 min at 1 kHz) every sample
is kept and the run's metrics are :func:`pendhil.metrics.response_metrics` of the
arrays, exactly as always. Past the bound the trace keeps every ``stride``-th sample
(the stride doubles each time the kept samples would exceed ``keep``, by default
:data:`DECIMATED_SAMPLES` = 20 000 — between keep/2 and keep samples spread evenly over
the whole run stay, for plots), and the metrics are streamed
(:class:`~.metrics.StreamingMetrics`, fed every sample, see there for what is
approximate). Memory: ``bound`` × the columns' widths × 8 bytes at most (reached at the
bound), ``keep`` × … after it, whatever the length of the run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..metrics import response_metrics
from .metrics import StreamingMetrics

#: samples kept exactly (10 min at 1 kHz); past it the trace is decimated, metrics stream
EXACT_SAMPLES = 600_000
#: samples a decimated trace keeps at most (for plots of the whole run)
DECIMATED_SAMPLES = 20_000
#: samples a producer gathers in Python lists before :meth:`BoundedTrace.add`
CHUNK = 4096

Counter = Callable[[Mapping[str, np.ndarray]], int]


class BoundedTrace:
    """Named columns (``widths``: name → values per sample, 0 for a scalar) filled chunk by
    chunk with :meth:`add`. ``metrics_options`` (keyword arguments of
    ``response_metrics``; None: no metrics) with the columns ``t``, ``x_column`` (the
    state in its first 6 values) and ``u``; ``u_nan_as_zero``: measure a NaN command as
    0 V (HIL: no frame sent).
    ``counters``: name → f(chunk) summed over every sample (exact at any length)."""

    def __init__(self, widths: Mapping[str, int], *, bound: int = EXACT_SAMPLES,
                 metrics_options: Mapping[str, Any] | None = None,
                 u_nan_as_zero: bool = False, x_column: str = "X",
                 keep: int = DECIMATED_SAMPLES,
                 counters: Mapping[str, Counter] | None = None) -> None:
        if bound < 2:
            raise ValueError(f"bound must be ≥ 2 samples, got {bound}")
        self.widths = dict(widths)
        self.bound = int(bound)
        self.keep = max(2, min(int(keep), self.bound))
        self.metrics_options = None if metrics_options is None else dict(metrics_options)
        self.u_nan_as_zero = u_nan_as_zero
        self.x_column = x_column
        self.counters = dict(counters or {})
        self.counts = dict.fromkeys(self.counters, 0)
        self.n = 0  # samples added
        self.stride = 1  # every stride-th sample is kept
        self.stream: StreamingMetrics | None = None
        self._chunks: list[dict[str, np.ndarray]] = []
        self._kept = 0

    @property
    def exact(self) -> bool:
        """True while every sample is kept (the metrics are the arrays')."""
        return self.stream is None

    def add(self, chunk: Mapping[str, Any]) -> None:
        """One chunk: every column with the same number of samples, in time order."""
        cols = {k: np.asarray(chunk[k], dtype=float if k != "flags" else np.int64)
                for k in self.widths}
        m = len(cols["t"])
        if m == 0:
            return
        for name, f in self.counters.items():
            self.counts[name] += int(f(cols))
        if self.stream is not None:
            self._feed(cols)
        idx = np.arange(self.n, self.n + m, dtype=np.int64)
        cols["_k"] = idx
        self.n += m
        if self.stride > 1:
            keep = idx % self.stride == 0
            cols = {k: v[keep] for k, v in cols.items()}
        self._chunks.append(cols)
        self._kept += len(cols["_k"])
        if self._kept > (self.bound if self.stream is None else self.keep):
            self._overflow()

    def _feed(self, cols: Mapping[str, np.ndarray]) -> None:
        assert self.stream is not None
        u = cols["u"]
        self.stream.add(cols["t"], cols[self.x_column][:, :6],
                        np.nan_to_num(u) if self.u_nan_as_zero else u)

    def _overflow(self) -> None:
        whole = self._joined()
        if self.stream is None and self.metrics_options is not None:
            self.stream = StreamingMetrics(**self.metrics_options)
            self._feed(whole)  # every sample so far (stride 1 until now)
        elif self.stream is None:
            self.stream = StreamingMetrics()  # decimated: no array metrics any more
        while self._kept > self.keep:
            self.stride *= 2
            keep = whole["_k"] % self.stride == 0
            whole = {k: v[keep] for k, v in whole.items()}
            self._kept = len(whole["_k"])
        self._chunks = [whole]

    def _joined(self) -> dict[str, np.ndarray]:
        if len(self._chunks) == 1:
            return self._chunks[0]
        if not self._chunks:
            return {k: np.zeros((0, w) if w else 0) for k, w in
                    [*self.widths.items(), ("_k", 0)]}
        keys = self._chunks[0].keys()
        return {k: np.concatenate([c[k] for c in self._chunks]) for k in keys}

    def arrays(self) -> dict[str, np.ndarray]:
        """The kept samples per column (all of them while :attr:`exact`), with ``k``, the
        samples' indices in the run."""
        whole = self._joined()
        self._chunks = [whole] if self._kept else []
        out = {k: v for k, v in whole.items() if k != "_k"}
        out["k"] = whole["_k"]
        return out

    def metrics(self) -> dict[str, Any]:
        """``response_metrics`` of every sample while :attr:`exact`, the streamed metrics
        past the bound (``{}`` without ``metrics_options`` or samples)."""
        if self.metrics_options is None or self.n == 0:
            return {}
        if self.stream is not None:
            return self.stream.result()
        a = self.arrays()
        u = np.nan_to_num(a["u"]) if self.u_nan_as_zero else a["u"]
        return response_metrics(a["t"], a[self.x_column][:, :6], u, **self.metrics_options)
