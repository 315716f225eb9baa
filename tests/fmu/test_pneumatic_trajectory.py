"""Whole trajectories of the pneumatic plant FMU against an independent integration of
docs/pneumatic-model.md's equations (scipy), and model exchange against co-simulation."""

from __future__ import annotations

import functools
import math

import fmpy
import numpy as np
import pytest

from helpers.pneumatic_doc import (
    DOC,
    R_GAS,
    STATE_NAMES,
    Plant,
    chamber_flows,
    null_pressure,
)

# ---- whole trajectories: an independent integration of the doc's equations ---------


def doc_rhs(t: float, y: np.ndarray, u_of, p: dict) -> np.ndarray:
    """The doc's pneumatic actuator with the Lagrange mechanics (consistent coupling),
    viscous friction, no stops reached: y = [x, ẋ, θ, θ̇, p_A, p_B, s, ṡ]."""
    x, v, th, w, p_a, p_b, sp, spd = y
    A, n, rts = p["A_p"], p["n_poly"], R_GAS * p["T_s"]
    s_ref = max(-p["u_max"], min(p["u_max"], u_of(t))) / p["u_max"]
    m_a, m_b, v_a, v_b = chamber_flows(p, sp, p_a, p_b, x)
    f_a = A * (p_a - p_b)
    # M ẍ + m_p L cosθ θ̈ = F_a − b ẋ + m_p L θ̇² sinθ;  m_p L cosθ ẍ + 4/3 m_p L² θ̈ = m_p g L sinθ
    m_s, m_p, L = p["m_s"], p["m_p"], p["L"]
    mass = np.array([[m_s + m_p, m_p * L * math.cos(th)],
                     [m_p * L * math.cos(th), 4 / 3 * m_p * L * L]])
    rhs = np.array([f_a - p["b"] * v + m_p * L * w * w * math.sin(th),
                    m_p * p["g"] * L * math.sin(th)])
    acc, alpha = np.linalg.solve(mass, rhs)
    w_v = p["omega_v"]
    return np.array([v, acc, w, alpha, (n * rts * m_a - n * p_a * A * v) / v_a,
                     (n * rts * m_b + n * p_b * A * v) / v_b, spd,
                     w_v * w_v * (s_ref - sp) - 2 * p["zeta_v"] * w_v * spd])


P_TRAJ = dict(DOC, L=0.2, g=9.81, omega_v=2 * math.pi * 100, zeta_v=0.7)


def u_held(t: float) -> float:
    """0.05 V + a 5 Hz sine of 0.3 V, held per 10 ms (a multiple of every step used)."""
    k = math.floor(t / 0.01 + 1e-9)
    return 0.05 + 0.3 * math.sin(2 * math.pi * 5 * k * 0.01)


@functools.cache
def reference_run() -> np.ndarray:
    """scipy Radau on the doc's equations over 0.3 s, sampled every 10 ms."""
    from scipy.integrate import solve_ivp

    p_star = null_pressure()
    y = np.array([0.0, 0.0, 0.01, 0.0, p_star, p_star, 0.0, 0.0])
    ref = [y]
    for k in range(30):  # the input held over each 10 ms, as the FMU holds it
        u_k = u_held(k * 0.01)
        sol = solve_ivp(doc_rhs, (k * 0.01, (k + 1) * 0.01), y, args=(lambda t, u=u_k: u, P_TRAJ),
                        method="Radau", rtol=1e-11, atol=[1e-12, 1e-11, 1e-12, 1e-11, 1e-5,
                                                          1e-5, 1e-12, 1e-9])
        y = sol.y[:, -1]
        ref.append(y)
    return np.array(ref)


@pytest.mark.parametrize(("h", "solver"), [(2.5e-4, 0), (1e-3, 0), (1e-2, 0), (1e-3, 1),
                                         (1e-2, 1)])
def test_cs_follows_an_independent_integration_of_the_docs_equations(md, unzipped, h,
                                                                      solver):
    """Viscous friction, the rod falling, the valve worked both ways: every state within
    1e-6 of its nominal scale at every 10 ms (the FMU at cs_tolerance 1e-10; at its
    default 1e-8 the falling rod amplifies the solver error to ≈ 2e-6), with either
    co-simulation solver (0 Dormand–Prince, 1 Rosenbrock)."""
    u_of = u_held
    ref = list(reference_run())
    plant = Plant(md, unzipped, friction=1, theta=0.01, cs_tolerance=1e-10, cs_solver=solver)
    got = [plant.get("x", "x_dot", "theta", "theta_dot", "p_A", "p_B", "spool", "spool_dot")]
    per = round(0.01 / h)
    for k in range(30):
        for _ in range(per):
            plant.step(h, u_of(k * 0.01))
        got.append(plant.get("x", "x_dot", "theta", "theta_dot", "p_A", "p_B", "spool",
                             "spool_dot"))
    ref_a, got_a = np.array(ref), np.array(got)
    assert np.ptp(ref_a[:, 0]) > 0.01 and np.ptp(ref_a[:, 4]) > 1e5  # it moved, it worked
    assert np.max(np.abs(ref_a[:, 0])) < DOC["stroke"]  # no stop: the reference has none
    scale = np.array([0.25, 0.5, 0.1, 1.0, 1e5, 1e5, 1.0, 100.0])
    err = np.max(np.abs(got_a - ref_a), axis=0) / scale
    assert np.all(err < 1e-6), dict(zip(STATE_NAMES[:4] + STATE_NAMES[6:], err, strict=True))
    plant.free()


def test_model_exchange_agrees_with_co_simulation(fmu):
    sig = np.array([(0.0, 0.3), (0.1, 0.3), (0.1, -0.5), (0.3, -0.5)],
                   dtype=[("time", float), ("u", float)])
    names = ["x", "x_dot", "theta", "p_A", "p_B"]
    kw = dict(stop_time=0.3, output_interval=1e-3, input=sig, output=names,
              start_values={"actuator": 1, "theta": 0.01})
    cs = fmpy.simulate_fmu(fmu, fmi_type="CoSimulation", **kw)
    me = fmpy.simulate_fmu(fmu, fmi_type="ModelExchange", relative_tolerance=1e-10, **kw)
    keep = np.r_[me["time"][1:] != me["time"][:-1], True]  # drop pre-event samples
    for name, tol in zip(names, (1e-7, 1e-5, 1e-6, 1.0, 1.0), strict=True):
        me_n = np.interp(cs["time"], me["time"][keep], me[name][keep])
        assert np.max(np.abs(cs[name] - me_n)) < tol, name
    assert np.ptp(cs["x"]) > 0.01
