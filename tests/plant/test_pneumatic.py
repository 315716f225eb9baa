"""The pneumatic actuator's numpy model (plant/pneumatic.py) against independent answers:
the analytic null equilibrium, the doc's closed forms against the model's own numerical
Jacobian, the stiffness along the stroke, energy conservation with the valve closed, and
the paper's eq. (24) (python-control as the frequency-response oracle) with the damping,
stiffness and gain fitted to the paper (DESIGN.md §7)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pendhil.plant import (
    PARAMETER_SETS,
    SOURCES,
    ParameterError,
    PendulumParams,
    closed_form,
    equivalent_params,
    fitted_form,
    linear_model,
    parameter_set,
)
from pendhil.plant import pneumatic as pn

PNEU = PendulumParams(actuator="pneumatic", friction="viscous")
R, RHO0, T0 = 287.058, 1.185, 293.15


@pytest.mark.parametrize(("change", "named"), [
    ({"V_dead": -1e-6}, "V_dead"), ({"V_dead": 0.0}, "V_dead"),
    ({"p_s": 1e5}, "p_s"), ({"b_cr": 0.0}, "b_cr"), ({"b_cr": 1.0}, "b_cr"),
    ({"r_lam": 0.2}, "r_lam"), ({"r_lam": 1.0}, "r_lam"),
    ({"omega_v": 0.0}, "omega_v"), ({"zeta_v": 0.0}, "zeta_v"), ({"leak": -0.1}, "leak"),
    ({"C_valve": 0.0}, "C_valve"), ({"n_poly": 1.5}, "n_poly"), ({"n_poly": 0.9}, "n_poly"),
    ({"T_s": 0.0}, "T_s"), ({"actuator": "hydraulic"}, "actuator"),
    ({"p_A_start": 0.5e5}, "p_A_start"), ({"p_B_start": 11e5}, "p_B_start"),
])
def test_bad_parameters_are_named(change, named):
    with pytest.raises(ParameterError, match=named):
        PNEU.replace(**change)


def test_parameter_sets_carry_a_source_for_every_changed_value():
    default = PendulumParams()
    for name, p in PARAMETER_SETS.items():
        assert p.actuator == "pneumatic"
        for field, value in p.as_dict().items():
            if value != getattr(default, field) and field != "actuator":
                assert field in SOURCES[name], (name, field)
    z = parameter_set("zagreb-fsb")
    assert z.A_p == pytest.approx(1.767e-4, rel=1e-3)
    assert (z.m_s, z.m_p, z.L, z.p_s, 2 * z.stroke) == (1.5, 0.06, 0.18, 7e5, 0.5)
    with pytest.raises(ParameterError, match="unknown parameter set 'nope'"):
        parameter_set("nope")


def test_null_equilibrium_is_the_analytic_root():
    # exhaust edge choked (p_0/p* ≤ b): p_s φ(p*/p_s) = p*, i.e. with r = p*/p_s
    # 1 − ((r − b)/(1 − b))² = r², a quadratic in r.
    for p in (PNEU, parameter_set("zagreb-fsb"), PNEU.replace(b_cr=0.4)):
        b = p.b_cr
        qa, qb, qc = 1.0 + (1 - b) ** 2, -2.0 * b, b * b - (1 - b) ** 2
        r = (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
        assert p.p_0 / (r * p.p_s) < b  # the choked assumption holds
        assert pn.null_pressure(p) == pytest.approx(r * p.p_s, rel=1e-9)
        # and it is a rest point of the chambers
        d = pn.derivatives(pn.initial_state(p), 0.0, p)
        assert abs(d[4]) < 1e-3 and abs(d[5]) < 1e-3  # Pa/s at ≈ 7.6 bar


def test_closed_forms_equal_the_numerical_jacobian_with_a_fast_spool():
    control = pytest.importorskip("control")  # python-control, the oracle
    fast = PNEU.replace(omega_v=1e6)
    c = closed_form(fast)
    assert c.max_rel_error < 2e-3
    assert c.T_D == pytest.approx((fast.m_s + fast.m_p) / fast.b)
    # the zero of F_a/u at −b/m (slider free)
    A, B, C = pn.linearize_slider(fast)
    zeros = control.zeros(control.ss(A, B, C, 0))
    finite = zeros[np.isfinite(zeros)]
    assert np.min(np.abs(finite + fast.b / (fast.m_s + fast.m_p))) < 1e-3 * fast.b
    # with the real spool (100 Hz) the form misses the response near 316 rad/s
    assert closed_form(PNEU).max_rel_error > 0.1
    # the fit is at least as good as the closed form on the band
    assert fitted_form(PNEU).max_rel_error <= closed_form(PNEU).max_rel_error


def test_stiffness_rises_towards_the_ends_as_sqrt_of_inverse_volumes():
    fast = PNEU.replace(omega_v=1e6, leak=0.0)

    def omega(x):
        A, _, _ = pn.linearize_slider(fast, x)
        ev = np.linalg.eigvals(A)
        mech = ev[(np.abs(ev.imag) > 1.0) & (np.abs(ev) < 1e3)]  # not the spool
        return float(np.max(np.abs(mech)))

    w0 = omega(0.0)
    for x in (0.1, 0.2, 0.24):
        va, vb = pn.volumes(x, fast)
        v0 = pn.volumes(0.0, fast)[0]
        want = math.sqrt((1 / va + 1 / vb) / (2 / v0))
        assert omega(x) / w0 == pytest.approx(want, rel=1e-4), x


def _energy(s, p):
    x, v, th, w, pa, pb = s[:6]
    va, vb = pn.volumes(x, p)
    vcx, vcy = v + p.L * w * math.cos(th), -p.L * w * math.sin(th)
    kin = 0.5 * p.m_s * v * v + 0.5 * p.m_p * (vcx**2 + vcy**2) \
        + 0.5 * (p.m_p * p.L**2 / 3.0) * w * w
    return (kin + p.m_p * p.g * p.L * math.cos(th)
            + (pa * va + pb * vb) / (p.n_poly - 1.0))


def test_valve_closed_conserves_energy_and_p_v_n():
    p = PNEU.replace(leak=0.0, friction="off", p_A_start=6e5, p_B_start=5e5)
    s0 = pn.initial_state(p, x=0.02, theta=0.3)
    sol = solve_ivp(lambda t, s: pn.derivatives(s, 0.0, p), (0, 0.5), s0,
                    method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    assert sol.success
    e0 = _energy(s0, p)
    pv0 = [s0[4] * pn.volumes(s0[0], p)[0] ** p.n_poly,
           s0[5] * pn.volumes(s0[0], p)[1] ** p.n_poly]
    for t in np.linspace(0, 0.5, 26):
        s = sol.sol(t)
        assert _energy(s, p) == pytest.approx(e0, rel=1e-8)
        va, vb = pn.volumes(s[0], p)
        assert s[4] * va**p.n_poly == pytest.approx(pv0[0], rel=1e-8)
        assert s[5] * vb**p.n_poly == pytest.approx(pv0[1], rel=1e-8)
    assert np.ptp(sol.y[0]) > 1e-3  # it moved: the check is not about a resting state


def _dphi(r, b):
    """dφ/dr of ISO 6358's subsonic branch (written again here)."""
    q = (r - b) / (1 - b)
    return -q / ((1 - b) * math.sqrt(1 - q * q))


def _realise(a, k_h, G_u, base):
    """Pneumatic parameters whose mid-stroke linearisation has these a, k_h, G_u."""
    pe = pn.null_pressure(base)
    n, rt = base.n_poly, R * base.T_s
    V = 2 * n * pe * base.A_p**2 / k_h
    K_q = G_u * V / (2 * base.A_p * n * rt)
    rho = RHO0 * math.sqrt(T0 / base.T_s)
    r1 = pe / base.p_s
    phi1 = math.sqrt(1 - ((r1 - base.b_cr) / (1 - base.b_cr)) ** 2)
    C_valve = K_q * base.u_max / (rho * base.p_s * phi1)
    K_c = a * V / (n * rt)
    leak = K_c / (C_valve * rho * (1.0 - _dphi(r1, base.b_cr)))  # choked exhaust
    return base.replace(V_dead=V - base.A_p * base.stroke, C_valve=C_valve, leak=leak)


def test_fitted_to_the_paper_x_and_theta_match_eq_24_within_2_percent():
    control = pytest.importorskip("control")  # python-control, the oracle
    paper = PendulumParams(td_coupling="consistent", friction="viscous")
    m = paper.m_s + paper.m_p
    # DESIGN §7's fit: T_D = m/b; a, k_h, G_u from 2ζΩ0, Ω0² and K0
    a = 2 * paper.zeta * paper.Omega_0 - paper.b / m
    k_h = paper.Omega_0**2 * m - a * paper.b
    G_u = paper.K_0 * paper.Omega_0**2 * m / paper.b
    assert (a, k_h, G_u) == pytest.approx((11.3, 467.0, 1816.0), rel=3e-3)
    p = _realise(a, k_h, G_u, PNEU.replace(omega_v=1e5))
    c = closed_form(p)
    assert (c.a, c.k_h, c.G_u) == pytest.approx((a, k_h, G_u), rel=1e-9)
    A8, B8, C8 = pn.linearize(p)
    w = np.logspace(-1, math.log10(316), 200)
    pneu = control.ss(A8, B8, C8[:2], 0)
    for coupling, limit in (("consistent", 0.02), ("cart", None)):
        A6, B6, C6 = linear_model(paper.replace(td_coupling=coupling))
        eq24 = control.ss(A6, B6, C6[:2], 0)
        got = control.frequency_response(pneu, w)
        want = control.frequency_response(eq24, w)
        err_x = np.max(np.abs(got.complex[0, 0] / want.complex[0, 0] - 1))
        err_th = np.max(np.abs(got.complex[1, 0] / want.complex[1, 0] - 1))
        if limit is not None:
            assert err_x < limit and err_th < limit, (err_x, err_th)
        else:  # the paper's cart coupling leaves θ/u far off (DESIGN §7: ≈ 100 %)
            assert err_x < 0.02 and err_th > 0.5, (err_x, err_th)


def test_equivalent_params_put_the_fit_into_eq_24():
    q = equivalent_params(PNEU)
    f = fitted_form(PNEU)
    assert (q.K_0, q.Omega_0, q.zeta, q.T_D) == (f.K_0, f.Omega_0, f.zeta, f.T_D)
    assert q.td_coupling == "consistent"
    assert equivalent_params(PendulumParams()) == PendulumParams()
    with pytest.raises(ParameterError, match="inside the stroke"):
        closed_form(PNEU, 0.3)
