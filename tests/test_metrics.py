"""response_metrics against hand-built signals whose metrics are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendhil.log.metrics import MetricsInputError, response_metrics, settling


def _X(t: np.ndarray, x: np.ndarray | float = 0.0, theta: np.ndarray | float = 0.0):
    X = np.zeros((len(t), 6))
    X[:, 0] = x
    X[:, 2] = theta
    return X


def test_ramp_settles_exactly_where_it_enters_the_2_percent_band():
    # θ = 0.1 until t = 1, then a straight line to 0 at t = 2: |θ| ≤ 2 % of 0.1 from t = 1.98
    dt = 1e-3
    t = np.arange(0, 10 + dt / 2, dt)
    theta = 0.1 * np.clip(2.0 - t, 0.0, 1.0)
    m = response_metrics(t, _X(t, theta=theta), np.zeros_like(t))
    assert m["settling_time"] == pytest.approx(1.98, abs=1.01 * dt)
    assert m["overshoot"] == 0.0
    assert m["balanced"] and math.isnan(m["fell_at"])


def test_exponential_decay_settling_iae_ise():
    tau, th0, T, dt = 0.2, 0.05, 8.0, 1e-4
    t = np.arange(0, T + dt / 2, dt)
    theta = th0 * np.exp(-t / tau)
    m = response_metrics(t, _X(t, theta=theta), np.zeros_like(t))
    # the final value (tail mean) is ~e^-38: the band is 2 % of θ0, crossed at τ ln 50
    assert m["settling_time"] == pytest.approx(tau * math.log(50), abs=2 * dt)
    assert m["iae_theta"] == pytest.approx(th0 * tau * (1 - math.exp(-T / tau)), rel=1e-6)
    assert m["ise_theta"] == pytest.approx(th0**2 * tau / 2 * (1 - math.exp(-2 * T / tau)),
                                           rel=1e-6)
    assert m["max_abs_theta"] == pytest.approx(th0)


def test_damped_oscillation_overshoot_is_the_first_trough():
    sigma, w, dt = 1.5, 9.0, 1e-5
    t = np.arange(0, 12, dt)
    theta = 0.1 * np.exp(-sigma * t) * np.cos(w * t)
    m = response_metrics(t, _X(t, theta=theta), np.zeros_like(t))
    # d/dt e^{-σt} cos ωt = 0  →  tan ωt = −σ/ω; the first trough after t = 0:
    ts = (math.pi - math.atan(sigma / w)) / w
    expected = -math.exp(-sigma * ts) * math.cos(w * ts)
    assert m["overshoot"] == pytest.approx(expected, rel=1e-6)


def test_overshoot_measured_against_the_final_value_for_x():
    # x goes from 0.1 to a residual 0.01 with one undershoot to 0.0 (−0.01 past final)
    dt = 1e-3
    t = np.arange(0, 20, dt)
    x = np.where(t < 1, 0.1 - 0.1 * t, np.where(t < 2, 0.01 * (t - 1), 0.01))
    m = response_metrics(t, _X(t, x=x), np.zeros_like(t))
    assert m["residual_x"] == pytest.approx(0.01)
    assert m["overshoot_x"] == pytest.approx(0.01 / 0.09, rel=1e-9)


def test_disturbance_segments_are_measured_from_the_disturbance():
    dt = 1e-3
    t = np.arange(0, 10, dt)
    kick = 5.0
    theta = np.where(t >= kick, 0.02 * np.clip(1.0 - (t - kick) / 0.5, 0, 1), 0.0)
    m = response_metrics(t, _X(t, theta=theta), np.zeros_like(t), disturbance_times=[kick])
    seg = m["segments"]
    assert [s["start"] for s in seg] == [0.0, kick]
    # the line 0.02 (1 − τ/0.5) reaches 2 % of 0.02 at τ = 0.49
    assert seg[1]["theta"]["settling_time"] == pytest.approx(0.49, abs=1.01 * dt)
    assert seg[0]["theta"]["settling_time"] == 0.0
    assert m["settling_time"] == seg[1]["theta"]["settling_time"]


def test_not_settled_is_nan():
    t = np.arange(0, 5, 1e-3)
    theta = 0.01 * np.sin(2 * np.pi * t)  # never decays
    m = response_metrics(t, _X(t, theta=theta), np.zeros_like(t))
    assert math.isnan(m["settling_time"])


def test_fall_is_detected_at_the_threshold_crossing():
    t = np.arange(0, 3, 1e-3)
    theta = 0.3 * t  # crosses 0.5 rad at t = 5/3
    m = response_metrics(t, _X(t, theta=theta), np.zeros_like(t))
    assert not m["balanced"]
    assert m["fell_at"] == pytest.approx(5 / 3, abs=1.01e-3)
    assert math.isnan(m["settling_time"])
    m2 = response_metrics(t, _X(t, x=0.2 * t), np.zeros_like(t), x_stroke=0.25)
    assert m2["fell_at"] == pytest.approx(1.25, abs=1.01e-3)


def test_effort_and_time_saturated():
    dt = 1e-4
    t = np.arange(0, 2 * np.pi, dt)
    u = 2.0 * np.sin(t)
    m = response_metrics(t, _X(t), u, u_limit=1.0)
    # |2 sin t| ≥ 1 on [π/6, 5π/6] and [7π/6, 11π/6]: 4π/3 in all
    assert m["time_saturated"] == pytest.approx(4 * np.pi / 3, abs=4 * dt)
    assert m["control_effort"] == pytest.approx(4 * np.pi, rel=1e-6)  # ∫ 4 sin² = 4π
    assert m["max_abs_u"] == pytest.approx(2.0, rel=1e-6)
    assert response_metrics(t, _X(t), u)["time_saturated"] == 0.0


def test_settling_of_a_quiet_signal_is_zero():
    t = np.linspace(0, 1, 101)
    r = settling(t, np.full(101, 1e-6), 1e-4)
    assert r["settling_time"] == 0.0 and r["overshoot"] == 0.0


@pytest.mark.parametrize("bad", ["shape", "length", "order", "empty"])
def test_bad_input_names_the_problem(bad):
    t = np.arange(0, 1, 0.1)
    X, u = _X(t), np.zeros_like(t)
    if bad == "shape":
        X = X[:, :2]
    elif bad == "length":
        u = u[:-1]
    elif bad == "order":
        t = t[::-1]
    else:
        t, X, u = t[:0], X[:0], u[:0]
    with pytest.raises(MetricsInputError):
        response_metrics(t, X, u)
