"""The pneumatic actuator of the plant FMU (actuator = 1, docs/pneumatic-model.md) against
answers that do not come from the FMU: the ISO 6358 flow balance of each chamber solved
with scipy's brentq (blocked piston, valve-at-null start), the analytic small-signal model
of the doc (a, k_h, G_u: the zero at −b/m and the pole pair), the gas-spring frequency
√(n p A² (1/V_A + 1/V_B)/m), conservation of p Vⁿ and of the energy with the valve closed,
the chamber identity d(pV) = n R T_s ṁ dt − (n − 1) p dV integrated along a run, and the
choked meter-out speed C ρ0 R T0 / A whatever the supply and the load.

The flow model below is written here from the doc's equations, independently of model.c.
"""

from __future__ import annotations

import ctypes
import functools
import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model, FMU2Slave
from scipy.optimize import brentq

from pendhil.fmu import fmu_path

R_GAS, RHO0, T0 = 287.058, 1.185, 293.15
NX = 12
STATE_NAMES = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot",
               "p_chamber_A", "p_chamber_B", "spool", "spool_dot",
               "coupling_offset", "coupling_slip_velocity")
IX, IV, IPA, IPB, IS = 0, 1, 6, 7, 8
#: the doc's defaults (and the paper's A_p, stroke, p_s, p_0, u_max, m_s, b)
DOC = dict(A_p=1.8e-4, stroke=0.25, p_s=10e5, p_0=1e5, u_max=5.0, m_s=0.91, m_p=0.06, b=26.0,
           V_dead=5e-6, T_s=293.15, C_valve=2.75e-8, b_cr=0.3, r_lam=0.995, leak=0.002,
           n_poly=1.2)


# ---- the doc's flow model, written independently -----------------------------------


def phi(r: float, b: float = DOC["b_cr"], r_lam: float = DOC["r_lam"]) -> float:
    if r <= b:
        return 1.0
    if r <= r_lam:
        return math.sqrt(1.0 - ((r - b) / (1.0 - b)) ** 2)
    return phi(r_lam, b, r_lam) * (1.0 - r) / (1.0 - r_lam)


def dphi(r: float, b: float = DOC["b_cr"], r_lam: float = DOC["r_lam"]) -> float:
    if r <= b:
        return 0.0
    if r <= r_lam:
        q = (r - b) / (1.0 - b)
        return -q / ((1.0 - b) * math.sqrt(1.0 - q * q))
    return -phi(r_lam, b, r_lam) / (1.0 - r_lam)


def mdot(c: float, p_u: float, p_d: float, t_s: float = DOC["T_s"]) -> float:
    """ISO 6358 mass flow, signed (kg/s)."""
    if p_u < p_d:
        return -mdot(c, p_d, p_u, t_s)
    return c * RHO0 * p_u * math.sqrt(T0 / t_s) * phi(p_d / p_u)


def mdot_partials(c: float, p_u: float, p_d: float) -> tuple[float, float]:
    """(∂ṁ/∂p_u, ∂ṁ/∂p_d) for p_u > p_d."""
    k, r = c * RHO0 * math.sqrt(T0 / DOC["T_s"]), p_d / p_u
    return k * (phi(r) - r * dphi(r)), k * dphi(r)


def null_pressure(p_s: float = DOC["p_s"], p_0: float = DOC["p_0"]) -> float:
    return brentq(lambda p: mdot(1.0, p_s, p) - mdot(1.0, p, p_0), p_0, p_s, xtol=1e-9)


# ---- driving the FMU -----------------------------------------------------------------


@pytest.fixture(scope="module")
def fmu() -> str:
    return str(fmu_path())


@pytest.fixture(scope="module")
def md(fmu):
    return fmpy.read_model_description(fmu)


@pytest.fixture(scope="module")
def unzipped(fmu):
    return fmpy.extract(fmu)


class Plant:
    """One instance (CS or ME) of the plant with actuator = 1."""

    def __init__(self, md, unzipped, kind: str = "cs", **values: float) -> None:
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        types = {v.name: v.type for v in md.modelVariables}
        cls = FMU2Slave if kind == "cs" else FMU2Model
        self.f = cls(guid=md.guid, unzipDirectory=unzipped,
                     modelIdentifier="PneumaticPendulum", instanceName=f"pneu-{kind}")
        self.f.instantiate()
        self.f.setupExperiment(startTime=0.0)
        values = {"actuator": 1, **values}
        for name, value in values.items():
            if types[name] == "Integer":
                self.f.setInteger([self.vr[name]], [int(value)])
            else:
                self.f.setReal([self.vr[name]], [float(value)])
        self.f.enterInitializationMode()
        self.f.exitInitializationMode()
        if kind == "me":
            self.f.enterContinuousTimeMode()
        self.t = 0.0

    def get(self, *names: str) -> np.ndarray:
        return np.array(self.f.getReal([self.vr[n] for n in names]))

    def step(self, h: float, u: float = 0.0, F_dist: float = 0.0) -> None:
        self.f.setReal([self.vr["u"], self.vr["F_dist"]], [u, F_dist])
        self.f.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    # model exchange
    def states(self) -> np.ndarray:
        x = (ctypes.c_double * NX)()
        self.f.getContinuousStates(x, NX)
        return np.array(x)

    def rhs(self, x: np.ndarray, u: float = 0.0) -> np.ndarray:
        self.f.setReal([self.vr["u"]], [u])
        self.f.setContinuousStates((ctypes.c_double * NX)(*x), NX)
        dx = (ctypes.c_double * NX)()
        self.f.getDerivatives(dx, NX)
        return np.array(dx)

    def jacobian(self, x0: np.ndarray) -> np.ndarray:
        cols = []
        for i in range(NX):
            h = 1e-7 * max(1.0, abs(x0[i]))
            e = np.zeros(NX)
            e[i] = h
            cols.append((self.rhs(x0 + e) - self.rhs(x0 - e)) / (2 * h))
        self.f.setContinuousStates((ctypes.c_double * NX)(*x0), NX)
        return np.column_stack(cols)

    def free(self) -> None:
        self.f.freeInstance()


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
    A, n, rts, c, leak = DOC["A_p"], DOC["n_poly"], R_GAS * DOC["T_s"], DOC["C_valve"], DOC["leak"]
    h = 2e-5
    rows = []
    for k in range(5000):  # 0.1 s of a 0.3 V sine at 20 Hz
        x, v, p_a, p_b, sg = plant.get("x", "x_dot", "p_A", "p_B", "spool")
        sig = max(-1.0, min(1.0, sg))
        op, cl = c * max(sig, 0) + leak * c, c * max(-sig, 0) + leak * c
        m_a = mdot(op, DOC["p_s"], p_a) - mdot(cl, p_a, DOC["p_0"])
        m_b = mdot(cl, DOC["p_s"], p_b) - mdot(op, p_b, DOC["p_0"])
        v_a = DOC["V_dead"] + A * (DOC["stroke"] + x)
        v_b = DOC["V_dead"] + A * (DOC["stroke"] - x)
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


# ---- whole trajectories: an independent integration of the doc's equations ---------


def doc_rhs(t: float, y: np.ndarray, u_of, p: dict) -> np.ndarray:
    """The doc's pneumatic actuator with the Lagrange mechanics (consistent coupling),
    viscous friction, no stops reached: y = [x, ẋ, θ, θ̇, p_A, p_B, s, ṡ]."""
    x, v, th, w, p_a, p_b, sp, spd = y
    A, n, rts, c, leak = p["A_p"], p["n_poly"], R_GAS * p["T_s"], p["C_valve"], p["leak"]
    s_ref = max(-p["u_max"], min(p["u_max"], u_of(t))) / p["u_max"]
    sig = max(-1.0, min(1.0, sp))
    op, cl = c * max(sig, 0) + leak * c, c * max(-sig, 0) + leak * c
    m_a = mdot(op, p["p_s"], p_a) - mdot(cl, p_a, p["p_0"])
    m_b = mdot(cl, p["p_s"], p_b) - mdot(op, p_b, p["p_0"])
    v_a = p["V_dead"] + A * (p["stroke"] + x)
    v_b = p["V_dead"] + A * (p["stroke"] - x)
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
