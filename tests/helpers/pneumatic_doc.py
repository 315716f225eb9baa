"""The pneumatic actuator's equations as docs/pneumatic-model.md writes them, coded here
independently of model.c (the ISO 6358 edge flow with its laminar tail, the
valve-at-null pressure), and the plant FMU with actuator = 1 driven through fmpy: the
oracle and the instrument of the pneumatic FMU tests."""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping

import numpy as np
from fmpy.fmi2 import FMU2Model, FMU2Slave
from scipy.optimize import brentq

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


def chamber_flows(p: Mapping[str, float], spool: float, p_a: float, p_b: float, x: float
                  ) -> tuple[float, float, float, float]:
    """The doc's valve and chambers with the parameters ``p``: the net mass flows into A
    and B (kg/s) at spool position ``spool`` (clipped to ±1, every edge open by ``leak``
    of ``C_valve``), chamber pressures ``p_a``, ``p_b`` and slider position ``x``, and the
    chamber volumes (m³): (ṁ_A, ṁ_B, V_A, V_B)."""
    c, leak = p["C_valve"], p["leak"]
    sig = max(-1.0, min(1.0, spool))
    op, cl = c * max(sig, 0) + leak * c, c * max(-sig, 0) + leak * c
    m_a = mdot(op, p["p_s"], p_a) - mdot(cl, p_a, p["p_0"])
    m_b = mdot(cl, p["p_s"], p_b) - mdot(op, p_b, p["p_0"])
    v_a = p["V_dead"] + p["A_p"] * (p["stroke"] + x)
    v_b = p["V_dead"] + p["A_p"] * (p["stroke"] - x)
    return m_a, m_b, v_a, v_b


def mdot_partials(c: float, p_u: float, p_d: float) -> tuple[float, float]:
    """(∂ṁ/∂p_u, ∂ṁ/∂p_d) for p_u > p_d."""
    k, r = c * RHO0 * math.sqrt(T0 / DOC["T_s"]), p_d / p_u
    return k * (phi(r) - r * dphi(r)), k * dphi(r)


def null_pressure(p_s: float = DOC["p_s"], p_0: float = DOC["p_0"]) -> float:
    return brentq(lambda p: mdot(1.0, p_s, p) - mdot(1.0, p, p_0), p_0, p_s, xtol=1e-9)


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

    def decoupled(self) -> int:
        """1 while the magnetic coupling slips (docs/pneumatic-model.md), else 0."""
        return self.f.getInteger([self.vr["decoupled"]])[0]

    def free(self) -> None:
        self.f.freeInstance()

    def close(self) -> None:
        """Terminate, then free the instance."""
        self.f.terminate()
        self.f.freeInstance()


