"""The pneumatic actuator in numpy: the right-hand side of docs/pneumatic-model.md, its
null equilibrium, its linearisation and the paper's equivalent K0, Ω0, ζ, T_D.

Written from the equations of docs/pneumatic-model.md (the contract with the plant FMU,
which implements them again in C); used to linearise the pneumatic plant for design and
as the FMU's test oracle. Units SI, pressures absolute (Pa); u in volts about the
valve's neutral, u > 0 opens P→A and B→E and pushes the slider towards +x.

State vector (:data:`STATE_NAMES`): x, ẋ, θ, θ̇ (m, m/s, rad from upright, rad/s, as in
eq. 22), p_A, p_B (chamber pressures, Pa), s, ṡ (normalised spool position, 1/s).

What this module leaves out, on purpose: the exact stick-slip and the end stops (the
FMU's hybrid modes). :func:`derivatives` is the smooth branch — friction ``off``,
``viscous`` (b·ẋ) or ``stribeck`` while sliding in the direction of ẋ — which is what a
linearisation sees and what a short open-loop run mid-stroke with viscous friction
exercises.

The paper's form. About an operating point at rest with the valve at null, the chambers
linearise to δṁ = K_q·u − K_c·δp, and with the slider m ẍ = F_a − b ẋ
(m = m_s + m_p) the force obeys exactly the paper's third-order model

    F_a/u = G_u (m s + b) / (m s² + (b + a m) s + a b + k_h)
          = K0 Ω0² (T_D s + 1) / (s² + 2ζΩ0 s + Ω0²),
    a = n R T_s K_c / V,  k_h = 2 n p_e A_p² / V,  G_u = 2 A_p n R T_s K_q / V,
    T_D = m/b,  Ω0² = (a b + k_h)/m,  2ζΩ0 = (b + a m)/m,  K0 = G_u b / (Ω0² m)

(:func:`closed_form`; V = V_dead + A_p·stroke at mid-stroke; away from it the
chambers differ and the form holds only approximately: 1/V is replaced by the mean of
1/V_A and 1/V_B). :func:`fitted_form` fits the same four numbers to the frequency
response of the numerically linearised actuator + slider (spool lag included) over
:data:`FIT_BAND` (0.1 to 100 rad/s). :func:`equivalent_params` gives the
:class:`PendulumParams` whose eq. (24) the design uses.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .params import ParameterError, PendulumParams

#: Gas constant of dry air, J/(kg·K).
R_AIR = 287.058
#: ISO 6358 reference density (kg/m³) and temperature (K) of the sonic conductance.
RHO0 = 1.185
T0 = 293.15

STATE_NAMES = ("x", "x_dot", "theta", "theta_dot", "p_A", "p_B", "s", "s_dot")
STATE_UNITS = ("m", "m/s", "rad", "rad/s", "Pa", "Pa", "1", "1/s")
#: The frequency band (rad/s) of the fit and of its reported error: the loop's band (the
#: designs' fastest pole is −50 rad/s). Above it the 100 Hz spool's phase lag dominates,
#: which the paper's second-order form cannot follow: fitted up to 316 rad/s the fit
#: trades the physical lead T_D = m/b for that lag (T_D → 0 with large dead volumes).
FIT_BAND = (0.1, 100.0)

Vector = NDArray[np.float64]


def flow_function(r: float, b_cr: float, r_lam: float) -> float:
    """ISO 6358's φ(r) for a pressure ratio r = p_d/p_u in [0, 1], with the linear
    laminar tail above ``r_lam`` (φ(1) = 0, continuous at r_lam)."""
    if r <= b_cr:
        return 1.0
    if r <= r_lam:
        q = (r - b_cr) / (1.0 - b_cr)
        return math.sqrt(max(1.0 - q * q, 0.0))
    q = (r_lam - b_cr) / (1.0 - b_cr)
    return math.sqrt(1.0 - q * q) * (1.0 - r) / (1.0 - r_lam)


def edge_flow(C: float, p_u: float, p_d: float, p: PendulumParams) -> float:
    """Mass flow (kg/s) through an edge of sonic conductance C (m³/(s·Pa)) from p_u to
    p_d (Pa abs); negative when p_d > p_u (ṁ(C, a, b) = −ṁ(C, b, a))."""
    if C == 0.0:
        return 0.0
    if p_d > p_u:
        return -edge_flow(C, p_d, p_u, p)
    if p_u <= 0.0:
        return 0.0
    return (C * RHO0 * p_u * math.sqrt(T0 / p.T_s)
            * flow_function(p_d / p_u, p.b_cr, p.r_lam))


def null_pressure(p: PendulumParams) -> float:
    """The valve-at-null equilibrium p* of a chamber (Pa): with equal leak conductances
    on both edges, ṁ(C, p_s, p*) = ṁ(C, p*, p_0) (independent of C)."""
    from scipy.optimize import brentq  # lazy: scipy.optimize costs to import

    def net(q: float) -> float:
        return edge_flow(1.0, p.p_s, q, p) - edge_flow(1.0, q, p.p_0, p)

    return float(brentq(net, p.p_0, p.p_s, xtol=1e-9, rtol=1e-15))


def volumes(x: float, p: PendulumParams) -> tuple[float, float]:
    """Chamber volumes (V_A, V_B), m³: A on the −x side, B on the +x side."""
    return p.V_dead + p.A_p * (p.stroke + x), p.V_dead + p.A_p * (p.stroke - x)


def start_pressures(p: PendulumParams) -> tuple[float, float]:
    """(p_A, p_B) at the start: ``p_A_start``/``p_B_start``, 0 meaning the equilibrium."""
    pe = null_pressure(p) if 0.0 in (p.p_A_start, p.p_B_start) else 0.0
    return (p.p_A_start or pe, p.p_B_start or pe)


def initial_state(p: PendulumParams, x: float = 0.0, theta: float = 0.0) -> Vector:
    """The state at rest at (x, θ) with the start pressures and the spool at null."""
    pa, pb = start_pressures(p)
    return np.array([x, 0.0, theta, 0.0, pa, pb, 0.0, 0.0])


def acting_force(state: ArrayLike, p: PendulumParams) -> float:
    """F_a = A_p (p_A − p_B), N: the force of the cylinder on the slider."""
    s = np.asarray(state, dtype=float)
    return float(p.A_p * (s[4] - s[5]))


def actuator_derivatives(x: float, v: float, pa: float, pb: float, s: float, sd: float,
                         u: float, p: PendulumParams) -> tuple[float, float, float]:
    """(ṗ_A, ṗ_B, s̈) of the valve and chambers (Pa/s, Pa/s, 1/s²) at piston position x
    (m) and speed v (m/s), chamber pressures pa, pb (Pa), spool s, ṡ and command u (V)."""
    s_ref = min(max(u, -p.u_max), p.u_max) / p.u_max
    sdd = p.omega_v**2 * (s_ref - s) - 2.0 * p.zeta_v * p.omega_v * sd
    sig = min(max(s, -1.0), 1.0)
    lk = p.leak * p.C_valve
    c_open = p.C_valve * max(sig, 0.0) + lk   # P→A and B→E
    c_close = p.C_valve * max(-sig, 0.0) + lk  # A→E and P→B
    md_a = edge_flow(c_open, p.p_s, pa, p) - edge_flow(c_close, pa, p.p_0, p)
    md_b = edge_flow(c_close, p.p_s, pb, p) - edge_flow(c_open, pb, p.p_0, p)
    va, vb = volumes(x, p)
    n, rt = p.n_poly, R_AIR * p.T_s
    dpa = n * rt / va * md_a - n * pa * p.A_p * v / va
    dpb = n * rt / vb * md_b + n * pb * p.A_p * v / vb
    return dpa, dpb, sdd


def smooth_friction(v: float, p: PendulumParams) -> float:
    """The sliding friction force (opposes +x motion), N: the smooth branch."""
    if p.friction == "off":
        return 0.0
    if p.friction == "viscous":
        return p.b * v
    d = 1.0 if v >= 0.0 else -1.0
    w = (abs(v) / p.v_s) ** p.delta
    return d * (p.F_c + (p.F_s - p.F_c) * math.exp(-w)) + p.b * v


def derivatives(state: ArrayLike, u: float, p: PendulumParams, *, F_dist: float = 0.0,
                tau_dist: float = 0.0) -> Vector:
    """d(state)/dt of the pendulum on the pneumatic actuator (see the module doc): the
    Lagrange equations of the uniform rod on the slider with the consistent coupling,
    Q_x = A_p (p_A − p_B) − F_fr + F_dist."""
    x, v, th, w, pa, pb, s, sd = (float(c) for c in np.asarray(state, dtype=float))
    dpa, dpb, sdd = actuator_derivatives(x, v, pa, pb, s, sd, u, p)
    fa = p.A_p * (pa - pb)
    fr = smooth_friction(v, p)
    sn, cs = math.sin(th), math.cos(th)
    M = p.m_s + p.m_p
    cent = p.m_p * p.L * w * w * sn
    torque = p.m_p * p.g * p.L * sn + tau_dist
    n_x = fa + F_dist + cent - 0.75 * cs * torque / p.L
    ddx = (n_x - fr) / (p.m_s + p.m_p * (1.0 - 0.75 * cs * cs))
    ddth = ((0.75 * p.g / p.L) * sn + 0.75 * tau_dist / (p.m_p * p.L**2)
            - 0.75 * cs / (p.L * M) * (fa + F_dist + cent - fr)) \
        / (1.0 - 0.75 * p.m_p / M * cs * cs)
    return np.array([v, ddx, w, ddth, dpa, dpb, sd, sdd])


def slider_derivatives(state: ArrayLike, u: float, p: PendulumParams) -> Vector:
    """d/dt of [x, ẋ, p_A, p_B, s, ṡ] for the actuator driving the slider alone,
    (m_s + m_p) ẍ = F_a − b ẋ: the plant of the paper's force model."""
    x, v, pa, pb, s, sd = (float(c) for c in np.asarray(state, dtype=float))
    dpa, dpb, sdd = actuator_derivatives(x, v, pa, pb, s, sd, u, p)
    ddx = (p.A_p * (pa - pb) - p.b * v) / (p.m_s + p.m_p)
    return np.array([v, ddx, dpa, dpb, sd, sdd])


def _jacobian(f: Callable[[Vector, float], Vector], x0: Vector, u0: float,
              scales: Vector) -> tuple[Vector, Vector]:
    """Central-difference (A, B) of f(x, u) about (x0, u0), step 1e-6 × scale."""
    n = x0.size
    A = np.zeros((n, n))
    for j in range(n):
        h = 1e-6 * scales[j]
        e = np.zeros(n)
        e[j] = h
        A[:, j] = (f(x0 + e, u0) - f(x0 - e, u0)) / (2.0 * h)
    hu = 1e-6
    B = ((f(x0, u0 + hu) - f(x0, u0 - hu)) / (2.0 * hu)).reshape(n, 1)
    return A, B


def _check_at(x: float, p: PendulumParams) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise ParameterError(f"operating point x must be a finite number of metres, "
                             f"got {x!r}")
    if abs(x) >= p.stroke:
        raise ParameterError(f"operating point x={x!r} m must lie inside the stroke "
                             f"±{p.stroke!r} m")
    return float(x)


def _viscous(p: PendulumParams) -> PendulumParams:
    return p if p.friction == "viscous" else p.replace(friction="viscous")


def linearize(p: PendulumParams, x: float = 0.0
              ) -> tuple[Vector, Vector, Vector]:
    """(A 8×8, B 8×1, C 3×8) of the pendulum on the pneumatic actuator about the upright
    at rest at slider position x (m), chambers at the null equilibrium, valve at null;
    viscous friction (the paper's linearisation assumption). C's rows give x, θ and
    F_a = A_p (p_A − p_B) (what the two pressure sensors measure)."""
    q = _viscous(p)
    x = _check_at(x, q)
    pe = null_pressure(q)
    x0 = np.array([x, 0.0, 0.0, 0.0, pe, pe, 0.0, 0.0])
    scales = np.array([1e-2, 1e-2, 1e-2, 1e-2, pe * 1e-2, pe * 1e-2, 1e-2, 1.0])
    A, B = _jacobian(lambda s, u: derivatives(s, u, q), x0, 0.0, scales)
    C = np.zeros((3, 8))
    C[0, 0] = C[1, 2] = 1.0
    C[2, 4], C[2, 5] = q.A_p, -q.A_p
    return A, B, C


def linearize_slider(p: PendulumParams, x: float = 0.0
                     ) -> tuple[Vector, Vector, Vector]:
    """(A 6×6, B 6×1, C 1×6) of :func:`slider_derivatives` about rest at x with the
    chambers at the null equilibrium; C gives F_a. The paper's force model F_a/u."""
    q = _viscous(p)
    x = _check_at(x, q)
    pe = null_pressure(q)
    x0 = np.array([x, 0.0, pe, pe, 0.0, 0.0])
    scales = np.array([1e-2, 1e-2, pe * 1e-2, pe * 1e-2, 1e-2, 1.0])
    A, B = _jacobian(lambda s, u: slider_derivatives(s, u, q), x0, 0.0, scales)
    C = np.zeros((1, 6))
    C[0, 2], C[0, 3] = q.A_p, -q.A_p
    return A, B, C


def frequency_response(A: ArrayLike, B: ArrayLike, C: ArrayLike, w: ArrayLike
                       ) -> NDArray[np.complex128]:
    """C (jωI − A)⁻¹ B for every ω (rad/s): rows = C's rows, columns = the ω."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    eye = np.eye(A.shape[0])
    return np.array([(C @ np.linalg.solve(1j * wk * eye - A, B))[:, 0]
                     for wk in np.asarray(w, dtype=float)]).T


@dataclass(frozen=True)
class PaperForm:
    """The paper's force-model numbers (K0 N/V, Ω0 rad/s, ζ, T_D s) and the small-signal
    quantities behind them (a 1/s, k_h N/m, G_u N/(V·s), p_e Pa, K_q kg/(s·V),
    K_c kg/(s·Pa); NaN where a fit does not give them), and how well the form matches
    the linearised actuator (largest relative error of F_a/u over :data:`FIT_BAND`)."""

    K_0: float
    Omega_0: float
    zeta: float
    T_D: float
    a: float
    k_h: float
    G_u: float
    p_e: float
    K_q: float
    K_c: float
    max_rel_error: float

    def as_dict(self) -> dict[str, float]:
        """Every number by name."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _form_response(K0: float, W0: float, z: float, TD: float, w: Vector
                   ) -> NDArray[np.complex128]:
    s = 1j * w
    g: NDArray[np.complex128] = K0 * W0**2 * (TD * s + 1.0) / (s * s + 2.0 * z * W0 * s + W0**2)
    return g


def _band() -> Vector:
    return np.logspace(math.log10(FIT_BAND[0]), math.log10(FIT_BAND[1]), 121)


def _error(K0: float, W0: float, z: float, TD: float, A: Vector, B: Vector, C: Vector
           ) -> float:
    w = _band()
    ref = frequency_response(A, B, C, w)[0]
    return float(np.max(np.abs(_form_response(K0, W0, z, TD, w) / ref - 1.0)))


def closed_form(p: PendulumParams, x: float = 0.0) -> PaperForm:
    """The paper's K0, Ω0, ζ, T_D from the doc's closed forms (module doc), at slider
    position x (m; exact at mid-stroke, x = 0). Spool lag ignored (quasi-static valve)."""
    q = _viscous(p)
    x = _check_at(x, q)
    pe = null_pressure(q)
    rho = RHO0 * math.sqrt(T0 / q.T_s)
    r1, r2 = pe / q.p_s, q.p_0 / pe
    # slope of φ at r (analytic, the regime of r): dφ/dr
    def dphi(r: float) -> float:
        if r <= q.b_cr:
            return 0.0
        if r <= q.r_lam:
            qq = (r - q.b_cr) / (1.0 - q.b_cr)
            return -qq / ((1.0 - q.b_cr) * math.sqrt(1.0 - qq * qq))
        return -flow_function(q.r_lam, q.b_cr, q.r_lam) / (1.0 - q.r_lam)
    # K_q: ∂ṁ_A/∂u; the supply edge opening (u > 0) and the exhaust edge closing (u < 0)
    # have the same slope at p* (p_s φ(p*/p_s) = p* φ(p_0/p*)); take their mean
    k_up = q.C_valve * rho * q.p_s * flow_function(r1, q.b_cr, q.r_lam)
    k_dn = q.C_valve * rho * pe * flow_function(r2, q.b_cr, q.r_lam)
    K_q = 0.5 * (k_up + k_dn) / q.u_max
    # K_c = −∂ṁ_A/∂p_A through the two leak edges
    lk = q.leak * q.C_valve * rho
    K_c = lk * (-dphi(r1) + flow_function(r2, q.b_cr, q.r_lam) - r2 * dphi(r2))
    va, vb = volumes(x, q)
    inv_v = 0.5 * (1.0 / va + 1.0 / vb)
    n, rt = q.n_poly, R_AIR * q.T_s
    a = n * rt * K_c * inv_v
    k_h = 2.0 * n * pe * q.A_p**2 * inv_v
    G_u = 2.0 * q.A_p * n * rt * K_q * inv_v
    m, b = q.m_s + q.m_p, q.b
    if b <= 0.0:
        raise ParameterError("the paper's form needs viscous friction b > 0 (T_D = m/b)")
    W0 = math.sqrt((a * b + k_h) / m)
    z = (b + a * m) / m / (2.0 * W0)
    TD = m / b
    K0 = G_u * b / (W0**2 * m)
    A, B, C = linearize_slider(q, x)
    return PaperForm(K0, W0, z, TD, a, k_h, G_u, pe, K_q, K_c,
                     _error(K0, W0, z, TD, A, B, C))


def fitted_form(p: PendulumParams, x: float = 0.0) -> PaperForm:
    """K0, Ω0, ζ, T_D fitted (least squares on log F_a/u, magnitude and phase, 121
    points log-spaced over :data:`FIT_BAND`) to the numerically linearised actuator +
    slider at x (m), spool lag included; started from :func:`closed_form`."""
    from scipy.optimize import least_squares  # lazy

    q = _viscous(p)
    start = closed_form(q, x)
    A, B, C = linearize_slider(q, x)
    w = _band()
    ref = frequency_response(A, B, C, w)[0]

    def resid(z: Vector) -> Vector:
        K0, W0, ze, TD = np.exp(z)
        d = np.log(_form_response(K0, W0, ze, TD, w) / ref)
        return np.concatenate([d.real, d.imag])

    z0 = np.log([start.K_0, start.Omega_0, start.zeta, start.T_D])
    sol = least_squares(resid, z0, xtol=1e-12, ftol=1e-12)
    K0, W0, ze, TD = (float(v) for v in np.exp(sol.x))
    nan = math.nan
    return PaperForm(K0, W0, ze, TD, nan, nan, nan, start.p_e, nan, nan,
                     _error(K0, W0, ze, TD, A, B, C))


@functools.lru_cache(maxsize=256)
def equivalent_params(p: PendulumParams, x: float = 0.0) -> PendulumParams:
    """The plant as the design sees it: ``p`` with K_0, Omega_0, zeta, T_D of the paper's
    form fitted to the pneumatic actuator at x (:func:`fitted_form`) and the consistent
    coupling (the pneumatic force acts on slider and rod alike). ``p`` unchanged for the
    paper actuator. Cached (the fit costs ≈ 0.1 s; a run's gains and estimator both ask)."""
    if p.actuator != "pneumatic":
        return p
    f = fitted_form(p, x)
    return p.replace(K_0=f.K_0, Omega_0=f.Omega_0, zeta=f.zeta, T_D=f.T_D,
                     td_coupling="consistent")
