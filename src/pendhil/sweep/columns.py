"""The metric columns of a sweep's table (what ``summary.metrics`` may name)."""

from __future__ import annotations

import functools

from ..metrics import response_metrics


@functools.lru_cache(maxsize=1)
def metric_keys() -> tuple[str, ...]:
    """The scalar keys of :func:`pendhil.metrics.response_metrics` (the table's metric
    columns, in its order) and ``saturated_steps``."""
    t = [0.0, 0.001, 0.002]
    X = [[0.0] * 6] * 3
    m = response_metrics(t, X, [0.0, 0.0, 0.0], u_limit=1.0)
    return tuple(k for k, v in m.items() if isinstance(v, (bool, int, float))) + (
        "saturated_steps",)


#: per-row timing columns a summary may also draw (s)
TIMING_COLUMNS = ("wall_s", "loop_s")
