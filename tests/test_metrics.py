"""response_metrics against hand-built signals whose metrics are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendhil.metrics import U_SAT_TOL, MetricsInputError, response_metrics, settling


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
    m = response_metrics(t, _X(t, x=x), np.zeros_like(t), reference=None)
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
    # |2 sin t| ≥ 1 − tol on [a, π − a] and [π + a, 2π − a], a = asin((1 − tol)/2)
    a = math.asin((1.0 - U_SAT_TOL) / 2.0)
    assert m["time_saturated"] == pytest.approx(2 * (np.pi - 2 * a), abs=4 * dt)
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


def test_quantised_command_at_the_limit_counts_as_saturated():
    # the applied command on the wire is a multiple of 0.2 mV: 2.6086 V for a 2.60870 V
    # limit. It sits at the limit for the second half of the run.
    t = np.arange(0, 1, 1e-3)
    lim = 2.608695652173913
    q = 2e-4
    u = np.where(t < 0.5, 0.0, q * np.floor(lim / q))
    assert u[-1] < lim
    m = response_metrics(t, _X(t), u, u_limit=lim)
    assert m["time_saturated"] == pytest.approx(0.5, abs=1.01e-3)
    # the DBC's valve quantum is within the tolerance (sim, HIL and analyze agree)
    from pendhil.can.contract import load_contract
    v = load_contract().valve
    assert v.signals[v.index["Voltage"]].scale <= U_SAT_TOL


def test_control_increments_show_chatter():
    t = np.arange(0, 1, 1e-3)
    smooth = 0.5 * np.sin(2 * np.pi * t)
    chatter = smooth + np.where(np.arange(len(t)) % 2 == 0, 0.4, -0.4)
    ms = response_metrics(t, _X(t), smooth)
    mc = response_metrics(t, _X(t), chatter)
    # smooth: Δu ≈ 0.5·2π·1e-3·cos → rms 0.5·2π·1e-3/√2
    assert ms["rms_du"] == pytest.approx(0.5 * 2 * np.pi * 1e-3 / math.sqrt(2), rel=1e-3)
    assert mc["rms_du"] == pytest.approx(0.8, rel=0.01)
    assert mc["max_abs_du"] == pytest.approx(0.8, rel=0.01)
    assert mc["u_std"] == pytest.approx(math.sqrt(0.125 + 0.16), rel=0.01)
    assert ms["balanced"] and mc["balanced"]


def test_end_stop_counts_as_fallen():
    # the FMU clamps x to exactly the stroke
    t = np.arange(0, 2, 1e-3)
    x = np.minimum(0.25 * t, 0.25)
    m = response_metrics(t, _X(t, x=x), np.zeros_like(t), x_stroke=0.25)
    assert not m["balanced"]
    assert m["fell_at"] == pytest.approx(1.0, abs=1.01e-3)


def test_settling_is_to_the_reference_not_to_a_drifting_tail():
    # x decays then drifts slowly away from 0: not settled to the reference 0
    t = np.arange(0, 12, 1e-3)
    x = 0.1 * np.exp(-2 * t) + 0.025 * t
    m = response_metrics(t, _X(t, x=x), np.zeros_like(t))
    assert math.isnan(m["settling_time_x"])
    m_old = response_metrics(t, _X(t, x=x), np.zeros_like(t), reference=None)
    assert m_old["segments"][0]["x"]["final"] > 0.25


@pytest.mark.parametrize("phase", [0.0, 0.7, 1.9, 3.3])
def test_limit_cycle_reported_independent_of_phase(phase):
    # a sustained 0.5 s oscillation of 20 mm about −5 mm: amplitude 20 mm, mean −5 mm,
    # whatever the phase at which the run ends
    t = np.arange(0, 10, 1e-3)
    x = -0.005 + 0.02 * np.sin(2 * np.pi * t / 0.5 + phase)
    theta = 0.05 * np.sin(2 * np.pi * t / 0.5 + phase + 1.0)
    m = response_metrics(t, _X(t, x=x, theta=theta), np.zeros_like(t))
    assert m["limit_cycle"] is True
    assert m["x_amplitude"] == pytest.approx(0.02, rel=1e-3)
    assert m["theta_amplitude"] == pytest.approx(0.05, rel=1e-3)
    assert m["residual_x"] == pytest.approx(-0.005, abs=2e-4)
    assert m["limit_cycle_period"] == pytest.approx(0.5, rel=1e-2)


def test_decaying_oscillation_is_not_a_limit_cycle():
    t = np.arange(0, 10, 1e-3)
    x = 0.02 * np.exp(-0.5 * t) * np.sin(2 * np.pi * t / 0.5)
    m = response_metrics(t, _X(t, x=x), np.zeros_like(t))
    assert m["limit_cycle"] is False


@pytest.mark.parametrize("seed", range(5))
def test_settling_of_a_noisy_settled_response_does_not_grow_with_the_run_length(seed):
    # θ = D e^{−t/τ} plus stationary white noise whose peaks (≈ 4.5 σ) exceed 2 % of D, like
    # the quantisation residual of the sim: the same response recorded for 8 s and for
    # 120 s (the 8 s run is the first 8 s of the 120 s one) has the same settling time.
    # With a bare 2 % band every later noise peak restarted the clock (120 s → ≈ 119 s).
    D, tau, sigma, dt = 0.01, 0.3, 6e-5, 1e-3
    t = np.arange(0, 120 + dt / 2, dt)
    noise = sigma * np.random.default_rng(seed).standard_normal(len(t))
    theta = D * np.exp(-t / tau) + noise
    assert np.max(np.abs(noise)) > 0.02 * D
    ts = {}
    for T in (8.0, 120.0):
        k = t <= T + dt / 2
        ts[T] = response_metrics(t[k], _X(t[k], theta=theta[k]), np.zeros(int(k.sum())))
    a, b = ts[8.0]["settling_time"], ts[120.0]["settling_time"]
    # the noise level is estimated from each run's own final 2 s (±5 % for 2000 samples):
    # the two estimates differ a little, and so may the last noise peak outside the band
    assert b == pytest.approx(a, abs=0.04)
    # the last exit has |D e^{−t/τ} + n| > band ≈ 6 σ, so D e^{−t/τ} lies within max|n| of it
    nmax = float(np.max(np.abs(noise)))
    for m in ts.values():
        assert tau * math.log(D / (6.5 * sigma + nmax)) <= m["settling_time"]
        assert m["settling_time"] <= tau * math.log(D / (5.5 * sigma - nmax))
        band = m["segments"][0]["theta"]["band"]
        assert band == pytest.approx(6 * sigma, rel=0.1)


def test_clean_response_band_is_two_percent_of_the_peak():
    t = np.arange(0, 8, 1e-3)
    r = settling(t, 0.05 * np.exp(-t / 0.2), 1e-4)
    assert r["band"] == pytest.approx(0.02 * 0.05)
    assert r["residual"] < 1e-12


def test_sustained_oscillation_after_a_decay_is_not_settled():
    # a decay into a steady ±1 mrad oscillation (10 % of the 10 mrad peak): the residual is
    # not small compared with the response, so widening the band to it would call an
    # undamped oscillation settled: NaN
    t = np.arange(0, 10, 1e-3)
    theta = 0.01 * np.exp(-t / 0.2) + 0.001 * np.sin(2 * np.pi * 3 * t)
    r = settling(t, theta, 1e-4, reference=0.0)
    assert math.isnan(r["settling_time"])
