"""The pneumatic actuator of the plant FMU (actuator = 1, docs/pneumatic-model.md) against
answers that do not come from the FMU: the ISO 6358 flow balance of each chamber solved
with scipy's brentq (blocked piston, valve-at-null start), the analytic small-signal model
of the doc (a, k_h, G_u: the zero at −b/m and the pole pair), the gas-spring frequency
√(n p A² (1/V_A + 1/V_B)/m), conservation of p Vⁿ and of the energy with the valve closed,
the chamber identity d(pV) = n R T_s ṁ dt − (n − 1) p dV integrated along a run, and the
choked meter-out speed C ρ0 R T0 / A whatever the supply and the load.

The flow model (tests/helpers/pneumatic_doc.py) is written from the doc's equations,
independently of model.c; whole trajectories: test_pneumatic_trajectory.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from helpers.pneumatic_doc import (
    DOC,
    IPA,
    IPB,
    IS,
    IV,
    IX,
    R_GAS,
    RHO0,
    T0,
    Plant,
    chamber_flows,
    mdot,
    mdot_partials,
    null_pressure,
    phi,
)

# ---- start pressures -----------------------------------------------------------------


def test_chambers_start_at_the_valve_at_null_equilibrium_unless_given(md, unzipped):
    p_star = null_pressure()
    plant = Plant(md, unzipped)
    p_a, p_b = plant.get("p_A", "p_B")
    assert p_a == pytest.approx(p_star, rel=1e-10) and p_b == pytest.approx(p_star, rel=1e-10)
    assert plant.get("F_a")[0] == 0.0
    # at rest with the valve at null nothing moves: the equilibrium is one
    for _ in range(200):
        plant.step(1e-3)
    assert plant.get("p_A")[0] == pytest.approx(p_star, rel=1e-9)
    assert plant.get("x")[0] == 0.0
    plant.free()
    plant = Plant(md, unzipped, p_A_start=4e5, p_B_start=3e5, p_s=6e5)
    assert list(plant.get("p_A", "p_B", "F_a")) == [4e5, 3e5, pytest.approx(1.8e-4 * 1e5)]
    plant.free()
    plant = Plant(md, unzipped, p_s=6e5, p_B_start=2e5)  # A at the 6 bar equilibrium
    assert plant.get("p_A")[0] == pytest.approx(null_pressure(p_s=6e5), rel=1e-10)
    plant.free()


# ---- blocked piston: the pressure gain curve ---------------------------------------


def blocked_steady_pressures(u: float, x: float = 0.0) -> tuple[float, float]:
    """ṁ_A = ṁ_B = 0 with the spool settled at σ = u / u_max."""
    c, sig, leak = DOC["C_valve"], max(-1.0, min(1.0, u / DOC["u_max"])), DOC["leak"]
    c_pa = c * max(sig, 0.0) + leak * c
    c_ae = c * max(-sig, 0.0) + leak * c
    c_pb, c_be = c_ae, c_pa
    p_s, p_0 = DOC["p_s"], DOC["p_0"]
    p_a = brentq(lambda p: mdot(c_pa, p_s, p) - mdot(c_ae, p, p_0), p_0, p_s, xtol=1e-7)
    p_b = brentq(lambda p: mdot(c_pb, p_s, p) - mdot(c_be, p, p_0), p_0, p_s, xtol=1e-7)
    return p_a, p_b


@pytest.mark.parametrize("u", [-0.02, 0.002, 0.01, 0.05, 1.0])
def test_blocked_piston_reaches_the_flow_balance_of_each_chamber(md, unzipped, u):
    # the slider held by a breakaway force far above any cylinder force (Stribeck, stuck)
    plant = Plant(md, unzipped, friction=2, F_s=1e5)
    for _ in range(240):  # 120 s: the leak-limited chamber settles in tens of seconds
        plant.step(0.5, u)
    p_a, p_b = blocked_steady_pressures(u)
    got_a, got_b, f_a, x = plant.get("p_A", "p_B", "F_a", "x")
    assert x == 0.0
    assert got_a == pytest.approx(p_a, rel=1e-6) and got_b == pytest.approx(p_b, rel=1e-6)
    assert f_a == pytest.approx(DOC["A_p"] * (p_a - p_b), abs=1e-3)
    plant.free()


def test_blocked_piston_force_curve_is_odd_and_saturates_at_the_full_force():
    """The pressure gain curve itself (oracle only): odd in u, steep at null (leak-limited
    gain), and the full force A_p (p_s − p_0) reached within a few % by 1 V."""
    us = np.array([0.001, 0.01, 0.1, 1.0])
    force = np.array([DOC["A_p"] * np.subtract(*blocked_steady_pressures(u)) for u in us])
    neg = np.array([DOC["A_p"] * np.subtract(*blocked_steady_pressures(-u)) for u in us])
    np.testing.assert_allclose(neg, -force, rtol=1e-6)
    assert np.all(np.diff(force) > 0)
    full = DOC["A_p"] * (DOC["p_s"] - DOC["p_0"])
    assert force[-1] > 0.97 * full and force[0] < 0.5 * full


def test_blocked_piston_integrates_the_inflow(md, unzipped):
    """∫ṁ_A dt = V_A Δp_A / (n R T_s) with x fixed, ṁ_A from the doc's flow model."""
    plant = Plant(md, unzipped, friction=2, F_s=1e5)
    h, u = 2e-5, 0.4
    p_a0 = plant.get("p_A")[0]
    c, leak = DOC["C_valve"], DOC["leak"]
    flows = []
    for _ in range(1000):  # 20 ms: the spool opens, chamber A fills
        p_a, sg = plant.get("p_A", "spool")
        sig = max(-1.0, min(1.0, sg))
        flows.append(mdot(c * max(sig, 0) + leak * c, DOC["p_s"], p_a)
                     - mdot(c * max(-sig, 0) + leak * c, p_a, DOC["p_0"]))
        plant.step(h, u)
    p_a, sg = plant.get("p_A", "spool")
    sig = max(-1.0, min(1.0, sg))
    flows.append(mdot(c * max(sig, 0) + leak * c, DOC["p_s"], p_a)
                 - mdot(c * max(-sig, 0) + leak * c, p_a, DOC["p_0"]))
    mass = float(np.trapezoid(flows, dx=h))
    v_a = DOC["V_dead"] + DOC["A_p"] * DOC["stroke"]
    assert p_a - p_a0 > 5e4  # a real fill, not a rounding
    assert mass == pytest.approx(v_a * (p_a - p_a0) / (DOC["n_poly"] * R_GAS * DOC["T_s"]),
                                 rel=2e-4)
    plant.free()


# ---- small signal: the doc's linearisation ---------------------------------------


def test_mid_stroke_jacobian_is_the_docs_linearisation(md, unzipped):
    """ME Jacobian at rest mid-stroke, valve at null, viscous friction, a light rod: the
    chamber rows are a, n p* A/V and the flow gain; the transfer spool → F_a is
    G_u (m s + b)/(m s² + (b + a m) s + a b + k_h) (zero at −b/m)."""
    m_p = 1e-6
    plant = Plant(md, unzipped, "me", friction=1, m_p=m_p)
    x0 = plant.states()
    J = plant.jacobian(x0)
    p_e = null_pressure()
    n, rts, A = DOC["n_poly"], R_GAS * DOC["T_s"], DOC["A_p"]
    V = DOC["V_dead"] + A * DOC["stroke"]
    c, leak = DOC["C_valve"], DOC["leak"]
    # K_c = −∂ṁ_A/∂p_A (leak edges), K_q = ∂ṁ_A/∂σ (the opening edge's flow per unit σ)
    _, d_in = mdot_partials(leak * c, DOC["p_s"], p_e)
    d_out, _ = mdot_partials(leak * c, p_e, DOC["p_0"])
    k_c = -(d_in - d_out)
    k_q = mdot(c, DOC["p_s"], p_e)
    assert k_q == pytest.approx(mdot(c, p_e, DOC["p_0"]), rel=1e-8)  # no kink at σ = 0
    a = n * rts * k_c / V
    assert J[IPA, IPA] == pytest.approx(-a, rel=1e-5)
    assert J[IPB, IPB] == pytest.approx(-a, rel=1e-5)
    assert J[IPA, IV] == pytest.approx(-n * p_e * A / V, rel=1e-7)
    assert J[IPB, IV] == pytest.approx(n * p_e * A / V, rel=1e-7)
    assert J[IPA, IS] == pytest.approx(n * rts * k_q / V, rel=1e-5)
    assert J[IPB, IS] == pytest.approx(-n * rts * k_q / V, rel=1e-5)
    assert abs(J[IPA, IX]) < 1e-6 * abs(J[IPA, IV])  # at rest and in balance: no x term
    # transfer spool → F_a of the FMU's own (x, ẋ, p_A, p_B) rows vs the doc's form
    keep = [IX, IV, IPA, IPB]
    Am, Bm = J[np.ix_(keep, keep)], J[keep, IS]
    Cm = np.array([0.0, 0.0, A, -A])
    m = DOC["m_s"] + m_p / 4  # m_eff at θ = 0
    b = DOC["b"]
    k_h = 2 * n * p_e * A * A / V
    g_u = 2 * A * n * rts * k_q / V
    for w in np.logspace(-1, 3, 13):
        s = 1j * w
        fmu_tf = Cm @ np.linalg.solve(s * np.eye(4) - Am, Bm)
        doc_tf = g_u * (m * s + b) / (m * s * s + (b + a * m) * s + a * b + k_h)
        assert abs(fmu_tf - doc_tf) <= 1e-4 * abs(doc_tf), w
    # zeros and poles of the FMU's transfer: the zero at −b/m, the pole pair of the doc
    poles = np.roots([m, b + a * m, a * b + k_h])
    lam = np.linalg.eigvals(Am)
    for pole in poles:
        assert np.min(np.abs(lam - pole)) < 1e-5 * abs(pole)
    plant.free()


@pytest.mark.parametrize("x", [0.0, 0.15, -0.2, 0.24])
def test_gas_spring_stiffens_towards_the_ends(md, unzipped, x):
    """Valve closed (leak 0, null), no friction: the pair ±jω with
    ω² = n p A² (1/V_A + 1/V_B) / m, rising towards the stops."""
    p_e, m_p = 5e5, 1e-6
    plant = Plant(md, unzipped, "me", friction=0, leak=0.0, m_p=m_p, x=x,
                  p_A_start=p_e, p_B_start=p_e)
    J = plant.jacobian(plant.states())
    keep = [IX, IV, IPA, IPB]
    lam = np.linalg.eigvals(J[np.ix_(keep, keep)])
    A, n = DOC["A_p"], DOC["n_poly"]
    v_a = DOC["V_dead"] + A * (DOC["stroke"] + x)
    v_b = DOC["V_dead"] + A * (DOC["stroke"] - x)
    omega = math.sqrt(n * p_e * A * A * (1 / v_a + 1 / v_b) / (DOC["m_s"] + m_p / 4))
    assert np.max(lam.imag) == pytest.approx(omega, rel=1e-6)
    assert np.max(np.abs(lam.real)) < 1e-6 * omega
    plant.free()


# ---- valve closed: p Vⁿ and the energy -------------------------------------------


def test_valve_closed_keeps_p_v_n_and_conserves_energy(md, unzipped):
    """leak 0, u 0, spool at rest at null: no flow. An unbalanced gas spring swings the
    slider and the rod falls: p Vⁿ constant per chamber and
    E = ½ m_s ẋ² + ½ m_p (ẋ² + 2 L ẋ θ̇ cos θ + 4/3 L² θ̇²) + m_p g L cos θ + Σ p V/(n − 1)
    conserved with friction off."""
    p = dict(DOC, L=0.2, g=9.81)
    plant = Plant(md, unzipped, friction=0, leak=0.0, p_A_start=6e5, p_B_start=4e5,
                  theta=0.05, cs_tolerance=1e-10)
    n, A, L, m_s, m_p = p["n_poly"], p["A_p"], p["L"], p["m_s"], p["m_p"]

    def observe():
        x, v, th, w, p_a, p_b = plant.get("x", "x_dot", "theta", "theta_dot", "p_A", "p_B")
        v_a = p["V_dead"] + A * (p["stroke"] + x)
        v_b = p["V_dead"] + A * (p["stroke"] - x)
        e = (0.5 * m_s * v * v
             + 0.5 * m_p * (v * v + 2 * L * v * w * math.cos(th) + 4 / 3 * L * L * w * w)
             + m_p * p["g"] * L * math.cos(th) + (p_a * v_a + p_b * v_b) / (n - 1))
        return x, p_a * v_a ** n, p_b * v_b ** n, e

    x0, ca0, cb0, e0 = observe()
    xs = []
    for _ in range(800):
        plant.step(1e-3)
        x, ca, cb, e = observe()
        xs.append(x)
        assert ca == pytest.approx(ca0, rel=1e-8) and cb == pytest.approx(cb0, rel=1e-8)
        assert e == pytest.approx(e0, rel=1e-9, abs=1e-7)
    assert max(xs) - min(xs) > 0.05 and max(map(abs, xs)) < DOC["stroke"]  # it swung, no stop
    assert abs(plant.get("theta")[0]) > 1.0  # the rod fell: the coupling is exercised
    plant.free()


def test_chamber_identity_holds_along_a_driven_run(md, unzipped):
    """d(p V) = n R T_s ṁ dt − (n − 1) p dV for each chamber, integrated (trapezoid) over a
    run with flow and motion; ṁ from the doc's flow model of the FMU's p and spool."""
    plant = Plant(md, unzipped, friction=1, theta=0.01)
    A, n, rts = DOC["A_p"], DOC["n_poly"], R_GAS * DOC["T_s"]
    h = 2e-5
    rows = []
    for k in range(5000):  # 0.1 s of a 0.3 V sine at 20 Hz
        x, v, p_a, p_b, sg = plant.get("x", "x_dot", "p_A", "p_B", "spool")
        m_a, m_b, v_a, v_b = chamber_flows(DOC, sg, p_a, p_b, x)
        rows.append((p_a * v_a, p_b * v_b, m_a, m_b, p_a * A * v, -p_b * A * v))
        plant.step(h, 0.3 * math.sin(2 * math.pi * 20 * k * h))
    r = np.array(rows)
    assert np.ptp(r[:, 0]) > 1.0 and np.max(np.abs(r[:, 4])) > 1.0  # flow and motion
    for pv, md_, pdv in ((0, 2, 4), (1, 3, 5)):
        lhs = r[-1, pv] - r[0, pv]
        rhs = n * rts * np.trapezoid(r[:, md_], dx=h) - (n - 1) * np.trapezoid(r[:, pdv], dx=h)
        scale = n * rts * np.trapezoid(np.abs(r[:, md_]), dx=h)
        assert abs(lhs - rhs) < 1e-4 * scale, (lhs, rhs, scale)
    plant.free()


# ---- bounds over a random command -------------------------------------------------


@pytest.mark.parametrize("seed", [1, 2])
def test_pressures_stay_in_the_supply_band(md, unzipped, seed):
    """Random ±5 V commands with stick-slip and the stops. At rest (ẋ = 0) every edge
    drives p into [p_0, p_s], so the band holds exactly; moving, only the piston can push
    a chamber out of it (the doc: "up to the polytropic compression of a moving
    piston"), so outside the band the chamber is being compressed (above p_s) or
    expanded (below p_0), or is already returning."""
    rng = np.random.default_rng(seed)
    plant = Plant(md, unzipped, theta=0.01)
    levels = rng.uniform(-5, 5, 150)
    p_0, p_s = DOC["p_0"], DOC["p_s"]
    rest, outside = 0, 0
    for k in range(3000):
        plant.step(1e-3, float(levels[k // 20]))
        v, p_a, p_b, dp_a, dp_b = plant.get("x_dot", "p_A", "p_B", "der(p_chamber_A)",
                                            "der(p_chamber_B)")
        if v == 0.0:
            rest += 1
            assert p_0 * (1 - 1e-9) <= min(p_a, p_b) and max(p_a, p_b) <= p_s * (1 + 1e-9)
        for p, dp, dv in ((p_a, dp_a, v), (p_b, dp_b, -v)):  # dv: sign of dV/dt
            if p > p_s * (1 + 1e-9):
                outside += 1
                assert dv < 0.0 or dp < 0.0
            if p < p_0 * (1 - 1e-9):
                outside += 1
                assert dv > 0.0 or dp > 0.0
    assert rest > 100 and outside > 0  # both situations were met
    plant.free()


# ---- choked meter-out -------------------------------------------------------------


def meter_out_speed(c: float, sigma: float) -> float:
    return c * sigma * RHO0 * R_GAS * T0 / DOC["A_p"]


@pytest.mark.parametrize(("p_s", "F_dist"), [(10e5, -30.0), (10e5, -60.0), (6e5, 0.0),
                                             (6e5, 20.0)])
@pytest.mark.parametrize("kick", [1.0, 0.8])
def test_choked_meter_out_speed_is_set_by_the_valve_alone(md, unzipped, p_s, F_dist, kick):
    """Both edges open at σ = 0.1 (C = 2.75e-9), B's exhaust choked: the steady speed is
    v* = C σ ρ0 R T0 / A_p whatever the supply and the load. The steady state (derived
    here: A's inflow matches its expansion at p_A = r* p_s with φ(r*) = r*, p_B from the
    force balance) is reached only over a stroke transit (the common pressure level
    is a slow mode), so the run starts at it, with the slider at v* (kick 1) or 20 % slow
    (kick 0.8: the fast mode brings it back); a fast spool (ω_v = 1e5) opens at once."""
    c, sigma, b, A = 2.75e-9, 0.1, DOC["b"], DOC["A_p"]
    v_star = meter_out_speed(c, sigma)
    r_star = brentq(lambda r: phi(r) - r, DOC["b_cr"], DOC["r_lam"])
    p_a = r_star * p_s
    p_b = p_a - (b * v_star - F_dist) / A
    assert DOC["p_0"] / p_b < DOC["b_cr"] and p_b < p_s  # a choked exhaust, a real state
    plant = Plant(md, unzipped, friction=1, leak=0.0, C_valve=c, p_s=p_s, m_p=1e-6, x=-0.2,
                  x_dot=kick * v_star, p_A_start=p_a, p_B_start=p_b, omega_v=1e5,
                  zeta_v=1.0)
    xs = []
    for _ in range(250):
        plant.step(1e-3, sigma * DOC["u_max"], F_dist)
        xs.append(plant.get("x")[0])
    v_meas = (xs[-1] - xs[-101]) / 0.1
    assert v_meas == pytest.approx(v_star, rel=1e-4 if kick == 1.0 else 1e-2)
    assert plant.get("p_B")[0] == pytest.approx(p_b, rel=1e-3)  # the load sets p_B only
    plant.free()


