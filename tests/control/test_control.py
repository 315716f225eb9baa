"""The discrete state-PI / state-P blocks against hand-built linear closed loops,
python-control as oracle, and each anti-windup mode's defining equation."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest
from scipy.signal import place_poles

from pendhil.control import ControlConfigError, StateP, StatePI, discretize
from pendhil.loop import FLAG_ANTIWINDUP, FLAG_HELD, FLAG_RATE_LIMITED, FLAG_SATURATED
from pendhil.plant import linear_model

TS = 1e-3
X0 = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
POLES = np.array([-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -6, -20])
WIDE = {"u_min": -1e9, "u_max": 1e9}


def _plant():
    A, B, _ = linear_model()
    return discretize(A, B, TS)


def _independent_statepi_gains():
    """Discrete state-PI gains by an independent route (not pendhil.design).

    The delta-form closed loop [[Aδ + Bδ Kp, Bδ], [KI, 0]] is similar to the state
    feedback loop of the augmented system [x; u] with input v = u̇:
    [[Aδ, Bδ], [0, 0]] + [0; 1] Kaug, Kaug = [Kp Aδ + KI, Kp Bδ]. scipy places Kaug; the
    member Kp ∝ e6 (only Ḟ) solves Kp Bδ = Kaug_u, then KI = Kaug_x − Kp Aδ.
    """
    Ad, Bd = _plant()
    Adl = (Ad - np.eye(6)) / TS
    Bdl = Bd / TS
    Aa = np.block([[Adl, Bdl], [np.zeros((1, 7))]])
    Ba = np.zeros((7, 1))
    Ba[6, 0] = 1.0
    mu = (np.exp(POLES * TS) - 1.0) / TS
    kaug = -place_poles(Aa, Ba, mu).gain_matrix[0]
    Kp = np.zeros(6)
    Kp[5] = kaug[6] / Bdl[5, 0]
    KI = kaug[:6] - Kp @ Adl
    return Kp, KI


KP, KI_ = _independent_statepi_gains()


def _closed_loop_matrix(Kp, KI):
    Ad, Bd = _plant()
    return np.block([[Ad + Bd @ Kp[None, :], Bd], [TS * KI[None, :], np.ones((1, 1))]])


def _run_block(block, n, x0=X0, plant=None):
    Ad, Bd = plant if plant is not None else _plant()
    x = x0.copy()
    X, U, W = [], [], []
    for _ in range(n):
        X.append(x.copy())
        W.append(block.w)
        u = block.step(tuple(float(v) for v in x))
        U.append(u)
        x = Ad @ x + Bd[:, 0] * u
    return np.array(X), np.array(U), np.array(W)


def test_independent_gains_place_the_discrete_poles():
    z = np.linalg.eigvals(_closed_loop_matrix(KP, KI_))
    got = np.sort_complex(np.log(z) / TS)
    assert np.allclose(got, np.sort_complex(POLES), atol=1e-5)


def test_unsaturated_statepi_equals_hand_built_closed_loop():
    n = 3000
    block = StatePI(KP, KI_, TS, antiwindup="none", **WIDE)
    X, U, W = _run_block(block, n)
    M = _closed_loop_matrix(KP, KI_)
    z = np.concatenate([X0, [0.0]])
    Z = []
    for _ in range(n):
        Z.append(z)
        z = M @ z
    Z = np.array(Z)
    scale = np.max(np.abs(Z), axis=0)
    assert np.all(np.abs(X - Z[:, :6]) <= 1e-7 * scale[:6])
    assert np.all(np.abs(W - Z[:, 6]) <= 1e-7 * scale[6])
    assert np.allclose(U, Z[:, :6] @ KP + Z[:, 6], rtol=0, atol=1e-7 * np.max(np.abs(U)))
    assert block.flags == 0


def test_unsaturated_statepi_equals_python_control_closed_loop():
    ct = pytest.importorskip("control")  # python-control, the oracle
    Ad, Bd = _plant()
    plant = ct.ss(Ad, Bd, np.eye(6), np.zeros((6, 1)), dt=TS)
    ctrl = ct.ss([[1.0]], TS * KI_[None, :], [[1.0]], KP[None, :], dt=TS)
    loop = ct.feedback(plant, ctrl, sign=+1)  # u = +ctrl(x): the paper's positive form
    n = 2000
    resp = ct.initial_response(loop, T=np.arange(n) * TS, X0=np.concatenate([X0, [0.0]]))
    block = StatePI(KP, KI_, TS, antiwindup="clamping", **WIDE)
    X, _, _ = _run_block(block, n)
    assert np.allclose(X.T, resp.outputs, rtol=1e-7, atol=1e-10)
    assert np.allclose(np.sort_complex(np.log(ct.poles(loop)) / TS), np.sort_complex(POLES),
                       atol=1e-5)


def test_reference_input_shifts_the_regulated_state():
    """With r = [x_ref, 0, …] the loop regulates x − r: the cart moves to x_ref."""
    Ad, Bd = _plant()
    block = StatePI(KP, KI_, TS, antiwindup="none", **WIDE)
    x = np.zeros(6)
    ref = (0.05, 0.0, 0.0, 0.0, 0.0, 0.0)
    for _ in range(20000):
        u = block.step(tuple(x), ref)
        x = Ad @ x + Bd[:, 0] * u
    assert x[0] == pytest.approx(0.05, abs=1e-6)
    assert abs(x[2]) < 1e-7


def test_statep_equals_minus_K_x_and_places_ackermann_poles():
    Ad, Bd = _plant()
    zp = np.exp(np.array([-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -6]) * TS)
    K = place_poles(Ad, Bd, zp).gain_matrix[0]  # python-control's acker: "not reachable"
    block = StateP(K, TS, **WIDE)
    X, U, _ = _run_block(block, 500)
    for k in range(500):
        assert U[k] == pytest.approx(-K @ X[k], rel=1e-12, abs=1e-15)
    z = np.linalg.eigvals(Ad - Bd @ K[None, :])
    assert np.allclose(np.sort_complex(z), np.sort_complex(zp), atol=1e-6)
    assert block.w == 0.0


# ---- limits and anti-windup -------------------------------------------------------------
GAINS_1 = {"Kp": [2.0, 0.0], "KI": [10.0, -4.0]}


def _pi(mode, **kw):
    return StatePI(GAINS_1["Kp"], GAINS_1["KI"], TS, u_min=-1.0, u_max=1.0,
                   antiwindup=mode, **kw)


def test_default_limits_are_the_valve_range():
    b = StatePI([1.0], [0.0], TS)
    assert (b.u_min, b.u_max) == (-5.0, 5.0)
    assert b.step([100.0]) == 5.0 and b.flags & FLAG_SATURATED


def test_antiwindup_none_keeps_integrating_while_saturated():
    b = _pi("none")
    x = (1.0, 0.0)  # Kp x = 2 > 1: saturated; integrand Ts·KI·x = +0.01 per step
    for _ in range(100):
        assert b.step(x) == 1.0
    assert b.w == pytest.approx(100 * TS * 10.0)
    assert b.flags == FLAG_SATURATED


def test_antiwindup_clamping_stops_only_when_integrand_pushes_out():
    b = _pi("clamping")
    for _ in range(100):
        assert b.step((1.0, 0.0)) == 1.0
    assert b.w == 0.0 and b.flags == FLAG_SATURATED | FLAG_ANTIWINDUP
    # still saturated (Kp x = 1.2) but the integrand now drives u back: integrate
    b.step((0.6, 0.5))  # Ts·KI·x = 1e-3·(6 − 2) = +0.004 > 0 → clamped
    assert b.w == 0.0
    b.step((0.6, 2.0))  # 1e-3·(6 − 8) = −0.002 < 0 → integrates
    assert b.w == pytest.approx(-0.002)
    assert b.flags == FLAG_SATURATED


def test_antiwindup_back_calculation_fixed_point():
    """In sustained saturation w settles where KI x + Kb (u_max − Kp x − w) = 0."""
    kb = 50.0
    b = _pi("back-calculation", Kb=kb)
    x = (1.0, 0.0)
    b.step(x)
    assert b.w == pytest.approx(TS * 10.0 + TS * kb * (1.0 - 2.0))  # one step by hand
    for _ in range(5000):
        b.step(x)
    assert b.w == pytest.approx(1.0 - 2.0 + 10.0 / kb, rel=1e-6)
    assert b.flags == FLAG_SATURATED | FLAG_ANTIWINDUP


def test_antiwindup_tracking_follows_the_applied_value():
    """The actuator delivers only 0.4 V although the block is inside its ±1 V limits:
    w settles where KI x + Kb (v − Kp x − w) = 0 with the applied v."""
    kb = 50.0
    b = _pi("tracking", Kb=kb)
    x = (0.2, 0.0)  # Kp x = 0.4
    v = 0.3
    for _ in range(5000):
        u = b.step(x)
        b.track(min(u, v))
    assert b.w == pytest.approx(v - 0.4 + TS * 0 + 2.0 / kb, rel=1e-6)
    assert b.flags & FLAG_ANTIWINDUP
    # without track() calls it is back-calculation on the block's own limits
    c = _pi("tracking", Kb=kb)
    for _ in range(5000):
        c.step((1.0, 0.0))
    assert c.w == pytest.approx(1.0 - 2.0 + 10.0 / kb, rel=1e-6)


def _windup_overshoot(mode):
    """Integrator plant ẋ = u (x: error from the set-point, x0 = 1), u = −2x − 4∫x
    (poles s² + 2s + 4), |u| ≤ 0.5: the classic wind-up overshoot test."""
    b = StatePI([-2.0], [-4.0], TS, u_min=-0.5, u_max=0.5, antiwindup=mode, Kb=10.0)
    x, lowest = 1.0, 1.0
    for _ in range(20000):
        u = b.step((x,))
        b.track(u)
        x += TS * u
        lowest = min(lowest, x)
    return -lowest, x


def test_windup_overshoot_without_antiwindup():
    overshoot, final = _windup_overshoot("none")
    # the unlimited loop (ζ = 0.5) would overshoot 16 %; wound up it is far worse
    assert overshoot > 0.5 and abs(final) < 1e-4


@pytest.mark.parametrize("mode", ["clamping", "back-calculation", "tracking"])
def test_antiwindup_removes_windup_overshoot(mode):
    overshoot, final = _windup_overshoot(mode)
    assert overshoot < 0.15 and abs(final) < 1e-4


def test_rate_limit_ramps_the_output():
    b = StatePI([1.0], [0.0], TS, rate_limit=100.0)  # 0.1 V per 1 ms step
    outs = [b.step([2.0]) for _ in range(25)]
    assert outs[:3] == pytest.approx([0.1, 0.2, 0.3])
    assert outs[19] == pytest.approx(2.0) and outs[24] == pytest.approx(2.0)
    b2 = StatePI([1.0], [0.0], TS, rate_limit=100.0)
    b2.step([2.0])
    assert b2.flags == FLAG_RATE_LIMITED


# ---- hold, reset, bumpless, snapshot ----------------------------------------------------
def test_nonfinite_state_holds_last_output_and_keeps_integrator():
    b = _pi("none")
    u1 = b.step((0.1, 0.0))
    w1 = b.w
    assert b.step((math.nan, 0.0)) == u1
    assert b.flags == FLAG_HELD and b.w == w1
    assert b.step((0.0, math.inf)) == u1
    assert b.hold() == u1  # the fault input of the loop
    b.step((0.1, 0.0))
    assert b.flags == 0 and b.w == pytest.approx(w1 + TS * 10.0 * 0.1)


def test_safe_output_on_fault():
    b = StatePI([1.0], [1.0], TS, on_fault="safe", u_safe=0.0, rate_limit=100.0)
    for _ in range(10):
        b.step([1.0])
    assert b.u == pytest.approx(1.0)
    assert b.step([math.nan]) == 0.0 and b.flags == FLAG_HELD
    assert b.step([1.0]) == pytest.approx(0.1)  # resumes rate-limited from neutral
    p = StateP([1.0, 1.0], TS, on_fault="safe")
    p.step([0.5, 0.0])
    assert p.hold() == 0.0 and p.flags == FLAG_HELD


def test_reset_and_bumpless_initialisation():
    b = StatePI(KP, KI_, TS)
    b.step(tuple(X0))
    b.reset(0.25)
    assert b.w == 0.25 and b.u == 0.0 and b.flags == 0
    x = (0.01, 0.02, -0.003, 0.01, 3.0, -20.0)
    w = b.initialize(x, 1.5)
    assert w == pytest.approx(1.5 - KP @ np.array(x))
    assert b.step(x) == pytest.approx(1.5)  # no bump at the switch-over
    with pytest.raises(ControlConfigError, match="finite"):
        b.reset(math.nan)


def test_snapshot_restore_replays_identically():
    b = StatePI(KP, KI_, TS, u_min=-0.5, u_max=0.5, antiwindup="back-calculation",
                rate_limit=300.0)
    Ad, Bd = _plant()
    x = X0.copy()
    for _ in range(50):
        x = Ad @ x + Bd[:, 0] * b.step(tuple(x))
    snap, xs = b.snapshot(), x.copy()

    def run(x):
        out = []
        for _ in range(100):
            u = b.step(tuple(x))
            out.append((u, b.w, b.flags))
            x = Ad @ x + Bd[:, 0] * u
        return out

    first = run(xs.copy())
    b.restore(snap)
    assert run(xs.copy()) == first


def test_step_allocates_nothing_that_survives():
    b = StatePI(KP, KI_, TS, u_min=-0.1, u_max=0.1, antiwindup="back-calculation")
    x = tuple(float(v) for v in X0)
    for _ in range(100):
        b.step(x)
    tracemalloc.start()
    base, _ = tracemalloc.get_traced_memory()
    for _ in range(10000):
        b.step(x)
    cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert cur - base < 512 and peak - base < 2048


@pytest.mark.parametrize("kwargs, word", [
    ({"Kp": [1.0], "KI": [1.0, 2.0]}, "KI has 2"),
    ({"Kp": [1.0], "KI": [1.0], "antiwindup": "magic"}, "antiwindup"),
    ({"Kp": [1.0], "KI": [1.0], "u_min": 1.0, "u_max": -1.0}, "u_min < u_max"),
    ({"Kp": [math.nan], "KI": [1.0]}, "Kp must be finite"),
    ({"Kp": [1.0], "KI": [1.0], "Kb": -1.0}, "Kb"),
    ({"Kp": [1.0], "KI": [1.0], "on_fault": "panic"}, "on_fault"),
    ({"Kp": [1.0], "KI": [1.0], "rate_limit": 0.0}, "rate_limit"),
])
def test_bad_configuration_names_the_problem(kwargs, word):
    with pytest.raises(ControlConfigError, match=word):
        StatePI(ts=TS, **kwargs)


@pytest.mark.parametrize("member", ["paper", "integrate:0"])
def test_block_with_design_gains_has_the_designed_z_poles(member):
    """pendhil.design's discrete gains in this block's recursion: the closed loop of the
    block (simulated, then identified) has z-poles e^(p·Ts) for the requested p."""
    from pendhil.design import statepi_gains

    A, B, _ = linear_model()
    poles = np.array([-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -6, -20])
    res = statepi_gains(A, B, poles, member=member, ts=TS)
    # identify the block's closed-loop matrix column by column from unit initial states
    Ad, Bd = _plant()
    M = np.zeros((7, 7))
    for j in range(7):
        z0 = np.zeros(7)
        z0[j] = 1.0
        blk = StatePI(res.Kp, res.KI, TS, antiwindup="none", w0=z0[6], **WIDE)
        u = blk.step(tuple(z0[:6]))
        M[:6, j] = Ad @ z0[:6] + Bd[:, 0] * u
        M[6, j] = blk.w
    got = np.sort_complex(np.log(np.linalg.eigvals(M)) / TS)
    assert np.allclose(got, np.sort_complex(poles), atol=1e-3 * np.abs(np.sort_complex(poles)))
