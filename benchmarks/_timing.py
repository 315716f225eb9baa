"""What the per-call benchmarks (libs.py, mac_cost.py) share: the median time of one call."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


def per_call_us(fn: Callable[[], Any], n: int, repeat: int) -> float:
    """The median over ``repeat`` runs of ``n`` back-to-back calls of ``fn``: µs per call."""
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(runs)
