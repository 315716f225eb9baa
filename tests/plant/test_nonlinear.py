"""The numpy reference of the nonlinear plant (tests/helpers/nonlinear_reference.py) against
independent answers (eq. 24, conservation laws), and the FMU against the reference
(CS at several step sizes, ME through fmpy's CVode), including a stick-slip episode."""

from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest

from helpers import nonlinear_reference as nl
from pendhil.fmu import fmu_path
from pendhil.plant import TD_COUPLINGS, PendulumParams, linear_model

STATES = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")
#: agreement of the FMU with the reference (max abs error over the run, per state)
CS_TOL = np.array([1e-8, 1e-6, 1e-7, 1e-6, 1e-5, 1e-3])
ME_TOL = np.array([1e-7, 2e-6, 1e-6, 5e-6, 2e-5, 5e-4])  # CVode at rtol 1e-9


@pytest.mark.parametrize("coupling", TD_COUPLINGS)
def test_reference_jacobian_at_origin_is_eq24(coupling):
    p = PendulumParams(friction="viscous", td_coupling=coupling)
    h = 1e-6
    J = np.column_stack([(nl.derivatives(h * e, 0.0, p) - nl.derivatives(-h * e, 0.0, p))
                         / (2 * h) for e in np.eye(6)])
    dB = (nl.derivatives(np.zeros(6), 1e-3, p) - nl.derivatives(np.zeros(6), -1e-3, p)) / 2e-3
    A, B, _ = linear_model(p)
    np.testing.assert_allclose(J, A, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(dB, B[:, 0], rtol=1e-12)


def _energy_momentum(X, p):
    v, th, w = X[:, 1], X[:, 2], X[:, 3]
    M = p.m_s + p.m_p
    E = (0.5 * M * v**2 + p.m_p * p.L * np.cos(th) * v * w
         + (2.0 / 3.0) * p.m_p * p.L**2 * w**2 + p.m_p * p.g * p.L * np.cos(th))
    P = M * v + p.m_p * p.L * np.cos(th) * w
    return E, P


def test_reference_conserves_energy_and_momentum_without_friction_and_force():
    """Independent of eq. (23): with no friction and F ≡ 0 the slider+rod system keeps its
    energy and horizontal momentum; a wrong sign or factor in the derivation breaks it."""
    p = PendulumParams(friction="off")
    t = np.linspace(0.0, 0.6, 301)
    tr = nl.simulate([0.0, 0.0, 0.5, 0.3, 0.0, 0.0], t, p)
    E, P = _energy_momentum(tr.X, p)
    assert tr.X[-1, 2] > 1.5  # it really swung
    assert np.ptp(E) < 1e-9 * abs(E[0]) + 1e-12
    assert np.ptp(P) < 1e-10
    assert abs(tr.X[-1, 0]) > 1e-3  # and the slider recoiled


def test_fmu_conserves_energy_and_momentum_without_friction_and_force():
    r = fmpy.simulate_fmu(str(fmu_path()), fmi_type="CoSimulation", stop_time=0.6,
                          output_interval=1e-3,
                          start_values={"friction": 0, "theta": 0.5, "theta_dot": 0.3},
                          output=list(STATES))
    p = PendulumParams(friction="off")
    E, P = _energy_momentum(np.column_stack([r[n] for n in STATES]), p)
    assert np.ptp(E) < 1e-7 * abs(E[0])
    assert np.ptp(P) < 1e-8


def _profile(t):
    """Drive of the stick-slip episode: breakaway, slide, stick, breakaway again."""
    u = 0.8 if t < 0.1 else (0.0 if t < 0.35 else -0.9)
    tau = 0.002 if 0.2 <= t < 0.25 else 0.0
    return u, 0.0, tau


BREAKS = (0.1, 0.2, 0.25, 0.35)
X0 = [0.0, 0.0, 0.004, 0.0, 0.0, 0.0]
T_END = 0.6


@pytest.fixture(scope="module")
def reference():
    t = np.arange(0.0, T_END + 1e-9, 1e-3)
    tr = nl.simulate(X0, t, PendulumParams(), _profile, breaks=BREAKS)
    kinds = [(m.stuck, m.end_stop) for _, m in tr.events]
    # the episode: starts stuck, slips, sticks mid-stroke, slips again
    assert kinds[:4] == [(True, 0), (False, 0), (True, 0), (False, 0)], tr.events
    return tr


def _cs_run(h):
    """The FMU in co-simulation, stepped at h with the inputs held over each step."""
    from fmpy.fmi2 import FMU2Slave

    path = str(fmu_path())
    md = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
                  modelIdentifier="PneumaticPendulum", instanceName="ref")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["theta"]], [X0[2]])
    s.enterInitializationMode()
    s.exitInitializationMode()
    n = round(T_END / h)
    t = np.arange(n + 1) * h
    states = [vr[name] for name in STATES]
    X = [s.getReal(states)]
    for k in range(n):
        s.setReal([vr["u"], vr["F_dist"], vr["tau_dist"]], list(_profile(round(t[k], 12))))
        s.doStep(currentCommunicationPoint=t[k], communicationStepSize=h)
        X.append(s.getReal(states))
    s.terminate()
    s.freeInstance()
    return t, np.array(X)


@pytest.mark.parametrize("h", [1e-3, 2.5e-4, 1e-2])
def test_fmu_cs_matches_reference_through_stick_slip(reference, h):
    t, X = _cs_run(h)
    ref = nl.simulate(X0, t, PendulumParams(), _profile, breaks=BREAKS) \
        if h != 1e-3 else reference
    err = np.max(np.abs(X - ref.X), axis=0)
    assert np.all(err < CS_TOL), dict(zip(STATES, err, strict=True))
    # the slider really was at rest mid-stroke for a while, exactly
    x = X[:, 0]
    rest = np.nonzero((np.abs(np.diff(x)) == 0.0) & (np.abs(x[1:]) > 0.01))[0]
    assert rest.size * h > 0.1


def _me_run(t_out, rtol=1e-9):
    """The FMU in model exchange through fmpy's CVode; states at t_out (after events)."""
    rows = []
    for b in (0.0, *BREAKS):
        if b > 0:
            rows.append((b, *_profile(b - 1e-12)))
        rows.append((b, *_profile(b)))
    rows.append((T_END, *_profile(T_END)))
    sig = np.array(rows, dtype=[("time", float), ("u", float), ("F_dist", float),
                                ("tau_dist", float)])
    r = fmpy.simulate_fmu(str(fmu_path()), fmi_type="ModelExchange", stop_time=T_END,
                          output_interval=1e-3, input=sig, relative_tolerance=rtol,
                          start_values={"theta": X0[2]}, output=list(STATES))
    t = r["time"]
    keep = np.r_[t[1:] != t[:-1], True]  # after-event samples only
    return np.column_stack([np.interp(t_out, t[keep], r[n][keep]) for n in STATES])


def test_fmu_me_matches_reference_through_stick_slip(reference):
    X = _me_run(reference.t)
    err = np.max(np.abs(X - reference.X), axis=0)
    assert np.all(err < ME_TOL), dict(zip(STATES, err, strict=True))


def test_reference_stuck_rod_is_a_pendulum_on_a_fixed_pivot():
    p = PendulumParams()
    s = np.array([0.0, 0.0, 0.3, 0.1, 5.0, 0.0])
    _, modes = nl.initial_modes(s, p)
    assert modes.stuck
    e = nl.evaluate(s, p, modes)
    assert e.dx[1] == 0.0
    assert e.dx[3] == pytest.approx(0.75 * p.g / p.L * math.sin(0.3), rel=1e-14)


def _print_agreement():  # pragma: no cover - `python tests/plant/test_nonlinear.py` for the report
    t = np.arange(0.0, T_END + 1e-9, 1e-3)
    ref = nl.simulate(X0, t, PendulumParams(), _profile, breaks=BREAKS)
    for h in (2.5e-4, 1e-3, 1e-2):
        tt, X = _cs_run(h)
        r = nl.simulate(X0, tt, PendulumParams(), _profile, breaks=BREAKS)
        print(f"CS h={h:g}:", dict(zip(STATES, np.max(np.abs(X - r.X), axis=0).round(12),
                                       strict=True)))
    for rtol in (1e-6, 1e-9):
        err = np.max(np.abs(_me_run(t, rtol) - ref.X), axis=0)
        print(f"ME CVode rtol={rtol:g}:", dict(zip(STATES, err.round(12), strict=True)))
    print("reference events:", [(round(a, 6), m.stuck, m.end_stop) for a, m in ref.events])


if __name__ == "__main__":  # pragma: no cover
    _print_agreement()
