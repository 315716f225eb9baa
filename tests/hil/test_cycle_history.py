"""The HIL session's history: plant truth or, with no truth (an external rig), the
estimate — both in the one bounded trace a co-simulation keeps, so a long session with an
external rig stays in bounded memory and its metrics are those of its arrays (checked
against ``response_metrics`` on the whole estimate, what the session reported before)."""

from __future__ import annotations

import math

import numpy as np

from pendhil.hil.history import HIST_CHUNK, CycleHistory
from pendhil.metrics import response_metrics
from pendhil.stream import BoundedTrace

TS = 1e-3
OPTS = {"u_limit": 2.6}


def _trace(bound: int = 600_000) -> BoundedTrace:
    return BoundedTrace({"t": 0, "X": 6, "u": 0}, bound=bound, metrics_options=OPTS,
                        u_nan_as_zero=True)


def _response(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(n) * TS
    X = np.zeros((n, 6))
    X[:, 2] = 0.01 * np.exp(-t) * np.cos(7 * t)  # a decaying swing of θ
    X[:, 0] = 0.003 * np.sin(3 * t)
    u = 0.05 * np.cos(5 * t)
    u[::97] = np.nan  # cycles where nothing was sent
    return t, X, u


def test_without_truth_the_estimate_is_the_history_and_its_metrics():
    n = 3 * HIST_CHUNK + 17
    t, X, u = _response(n)
    h = CycleHistory(_trace())
    for k in range(n):
        h.command(u[k], has_truth=False)
        h.estimate(t[k], X[k], u[k])
    h.flush()
    a = h.trace.arrays()
    np.testing.assert_array_equal(a["t"], t)
    np.testing.assert_array_equal(a["X"], X)
    np.testing.assert_array_equal(np.isnan(a["u"]), np.isnan(u))
    expected = response_metrics(t, X, np.nan_to_num(u), **OPTS)
    got = h.trace.metrics()
    for key in ("balanced", "max_abs_theta", "max_abs_x", "max_abs_u", "iae_theta",
                "control_effort", "rms_du", "duration", "samples"):
        assert got[key] == expected[key], key


def test_without_truth_a_long_session_stays_bounded():
    bound = 2000
    n = 20 * HIST_CHUNK
    t, X, u = _response(n)
    h = CycleHistory(_trace(bound))
    for k in range(n):
        h.estimate(t[k], X[k], u[k])
        assert len(h.t) <= HIST_CHUNK  # never more than a chunk in Python lists
    h.flush()
    assert h.trace.n == n
    assert len(h.trace.arrays()["t"]) <= bound  # decimated past the bound
    m = h.trace.metrics()  # streamed: still of every cycle
    assert m["samples"] == n and math.isclose(m["duration"], t[-1])


def test_with_truth_the_command_joins_the_cycle_it_follows():
    h = CycleHistory(_trace())
    for k in range(5):
        h.truth(k * TS, (0.0, 0.0, 0.001 * k, 0.0, 0.0, 0.0, 1e5, 1e5, 0.0))
        h.command(0.1 * k if k != 2 else math.nan, has_truth=True)
    h.flush()
    a = h.trace.arrays()
    np.testing.assert_array_equal(a["X"][:, 2], 0.001 * np.arange(5))
    assert a["u"][1] == 0.1 and math.isnan(a["u"][2])
