"""Long sessions in bounded memory: lock-step HIL and co-simulation past the exact bound.

The bound (``exact_samples``, 600 000 samples by default) is lowered to a few hundred
samples so a run of seconds takes the streaming path: the result must keep a bounded
number of samples, the Python memory a run holds at its peak must not grow with the
run's length, and the streamed metrics must equal the metrics of the complete arrays of
the same (deterministic) run — exactly, to rounding, or, for settling times, the same or
later by at most 1 % + 2 samples (``pendhil.stream.settle``). Nothing here is timed.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from pendhil.cosim.master import run_metrics
from pendhil.cosim.session import RunResult, simulate
from pendhil.hil.config import RunnerTiming
from pendhil.hil.result import HilResult
from pendhil.hil.session import SessionConfig, run_session
from pendhil.metrics import response_metrics
from pendhil.scenario import build_runs, load_scenario
from pendhil.stream import BoundedTrace, StreamingMetrics, TimingSamples

BOUND = 400
TS = 1e-3
#: streamed sums (trapezoids, Δu, std) are added in another order: relative rounding
ROUNDING = 1e-9
SETTLING = ("settling_time", "settling_time_x")


def _sim(duration: float, bound: int | None = None) -> RunResult:
    scenario = dataclasses.replace(load_scenario("default"), duration=duration)
    built = build_runs(scenario)[0]  # a fresh build: the blocks carry state
    if bound is None:
        res = simulate(built)
    else:
        res = simulate(built, exact_samples=bound)
    res.metrics = run_metrics(built, res)
    return res


def _hil(duration: float, bound: int | None = None) -> HilResult:
    timing = RunnerTiming() if bound is None else RunnerTiming(exact_samples=bound)
    return run_session(SessionConfig(lockstep=True, duration=duration, record=False,
                                     timing=timing))[0]


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        elif isinstance(v, list):
            for i, item in enumerate(v):
                out.update(_flat(item, f"{prefix}{k}[{i}]."))
        else:
            out[prefix + k] = v
    return out


def _assert_close(exact: dict[str, Any], streamed: dict[str, Any]) -> None:
    a, b = _flat(exact), _flat(streamed)
    assert a.keys() == b.keys()
    for k, x in a.items():
        y = b[k]
        if isinstance(x, float) and math.isnan(x):
            assert math.isnan(y), k
        elif k.rsplit(".", 1)[-1] in SETTLING:
            assert x <= y + 1e-12 <= x + 0.01 * x + 2 * TS + 1e-12, (k, x, y)
        elif isinstance(x, bool) or isinstance(x, int):
            assert x == y, k
        else:
            assert y == pytest.approx(x, rel=ROUNDING, abs=1e-15), k


def _peak(run: Callable[[], Any]) -> tuple[int, Any]:
    """Peak traced Python memory (bytes) above the start while ``run()`` runs."""
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        result = run()
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    return peak, result


def test_sim_streamed_metrics_equal_the_arrays_metrics_of_the_same_run() -> None:
    exact, streamed = _sim(8.0), _sim(8.0, BOUND)
    assert streamed.streamed is not None and streamed.samples == len(exact.t) == 8001
    assert BOUND // 2 <= len(streamed.t) <= BOUND
    # the decimated trace is the run's own samples, spread over the whole run
    k = np.rint(streamed.t / TS).astype(int)
    np.testing.assert_array_equal(streamed.X, exact.X[k])
    np.testing.assert_array_equal(streamed.u, exact.u[k])
    assert streamed.t[-1] > 7.5
    _assert_close(exact.metrics, streamed.metrics)
    assert streamed.metrics["saturated_steps"] == exact.metrics["saturated_steps"]


def test_hil_lockstep_streamed_metrics_equal_the_arrays_metrics() -> None:
    exact, streamed = _hil(6.0), _hil(6.0, BOUND)
    assert streamed.extra["cycles"] == exact.extra["cycles"] == 6000
    h = streamed.history
    assert BOUND // 2 <= len(h["t"]) <= BOUND and h["X"].shape == (len(h["t"]), 6)
    k = np.rint(h["t"] / TS).astype(int)
    np.testing.assert_array_equal(h["X"], exact.history["X"][k])
    _assert_close(exact.extra["metrics"], streamed.extra["metrics"])
    d_exact, d_streamed = exact.to_dict(), streamed.to_dict()
    d_exact.pop("metrics")
    d_streamed.pop("metrics")
    assert d_exact == d_streamed  # every other number of --json is the same


def test_sim_memory_does_not_grow_with_the_run_length() -> None:
    # one run first, unmeasured: one-time allocations (lazy imports, caches) fall into
    # whichever run comes first otherwise. Then 32 s against 128 s: both are past the
    # fixed-size buffers (the native loop's 4096-step chunk arrays, the trace's exact
    # window), which an 8 s run does not fill (it peaked 1.4 MB lower than 32 s).
    _sim(8.0, BOUND)
    p1, r1 = _peak(lambda: _sim(32.0, BOUND))
    p4, r4 = _peak(lambda: _sim(128.0, BOUND))
    assert r4.samples == 128001 and len(r4.t) <= BOUND and len(r1.t) <= BOUND
    # the old code held ~700 B per step: 96 000 more steps would be ~67 MB more
    assert p4 - p1 < 1_000_000, (p1, p4)


def test_hil_lockstep_memory_does_not_grow_with_the_run_length() -> None:
    p1, r1 = _peak(lambda: _hil(2.0, BOUND))
    p4, r4 = _peak(lambda: _hil(8.0, BOUND))
    assert r4.extra["cycles"] == 8000 and len(r4.history["t"]) <= BOUND
    # the old code held ~440 B per cycle: 6000 more cycles would be ~2.6 MB more
    assert p4 - p1 < 600_000, (p1, p4)


def test_timing_percentiles_exact_up_to_the_bound_then_from_the_histogram() -> None:
    rng = np.random.default_rng(3)
    values = rng.lognormal(math.log(50e-6), 0.8, 20_000)
    exact, hist = TimingSamples(bound=len(values)), TimingSamples(bound=1000,
                                                                  thresholds=(1e-3,))
    exact.extend(values)
    hist.extend(values)
    assert exact.exact and not hist.exact
    keys = ("p50", "p99", "max")
    a, b = exact.percentiles_us(keys), hist.percentiles_us(keys)
    assert a["p50"] == float(np.percentile(values * 1e6, 50))
    assert b["max"] == a["max"]
    for k in ("p50", "p99"):
        assert b[k] == pytest.approx(a[k], rel=0.011)
    assert hist.above[1e-3] == int(np.count_nonzero(values > 1e-3))
    assert len(hist) == len(values)


def test_streaming_metrics_cover_segments_and_saturation_in_any_chunking() -> None:
    """An independent response: a damped oscillation in θ and x, disturbed at 3 s and
    6 s, a command that saturates; fed in uneven chunks."""
    t = np.arange(9001) * TS
    seg = np.where(t < 3, t, np.where(t < 6, t - 3, t - 6))
    theta = 0.01 * np.exp(-2 * seg) * np.cos(9 * seg)
    x = -0.004 * np.exp(-1.5 * seg) * np.sin(7 * seg)
    X = np.zeros((len(t), 6))
    X[:, 0], X[:, 2] = x, theta
    u = np.clip(400 * theta, -2.5, 2.5)
    opts = {"u_limit": 2.5, "disturbance_times": [3.0, 6.0, 20.0], "x_stroke": 0.25}
    exact = response_metrics(t, X, u, **opts)
    sm = StreamingMetrics(**opts)
    cuts = [0, 1, 2, 999, 3000, 3001, 5999, 6000, 7777, len(t)]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        sm.add(t[a:b], X[a:b], u[a:b])
    got = sm.result()
    assert len(got["segments"]) == 3 and exact["time_saturated"] > 0
    _assert_close(exact, got)
    trace = BoundedTrace({"t": 0, "X": 6, "u": 0}, bound=BOUND, metrics_options=opts)
    for a in range(0, len(t), 1000):
        trace.add({"t": t[a:a + 1000], "X": X[a:a + 1000], "u": u[a:a + 1000]})
    assert not trace.exact and len(trace.arrays()["t"]) <= BOUND
    _assert_close(exact, trace.metrics())
