"""The plant FMU (fmu/): model description, CS and ME runs, physics checks, FMU state
(bad parameters and inputs: test_fmu_bad_input.py). Oracles: eq. (24) from the appendix
(pendhil.plant.linear_model), conservation laws, the printed appendix values, and the
FMI standard as checked by fmpy."""

from __future__ import annotations

import ctypes
import math
import re

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from helpers.plant_instance import (
    COUPLING_STATES,
    HEADER,
    INPUTS,
    NX,
    OUTPUTS,
    PNEU_STATES,
    STATES,
    Instance,
    continuous_states,
    params_of,
)
from pendhil.plant import (
    FRICTION_MODELS,
    TD_COUPLINGS,
    PendulumParams,
    linear_model,
)

# ---- model description ------------------------------------------------------------


def test_fmu_validates_and_documents_every_variable(fmu, md):
    assert validate_fmu(fmu) == []
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier \
        == "PneumaticPendulum"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.numberOfEventIndicators == 4
    by_name = {v.name: v for v in md.modelVariables}
    for v in md.modelVariables:
        assert v.description, v.name
    for name in (*INPUTS, *OUTPUTS):
        assert by_name[name].unit, name
    assert [v.name for v in md.modelVariables if v.causality == "input"] == list(INPUTS)
    assert [o.variable.name for o in md.outputs] == list(OUTPUTS)
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in
                                                          (*STATES, *PNEU_STATES,
                                                           *COUPLING_STATES)]
    assert {u.name for u in md.unitDefinitions} >= {"m", "rad", "N", "V", "Pa", "N.m"}


def test_parameters_are_pendulum_params_with_appendix_defaults(md):
    p = PendulumParams()
    by_name = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    fields = set(p.as_dict())
    assert fields <= set(by_name), fields - set(by_name)
    for name, value in params_of(p).items():
        v = by_name[name]
        assert float(v.start) == pytest.approx(value, rel=1e-15), name
    assert by_name["friction"].type == by_name["td_coupling"].type == "Integer"
    assert int(by_name["friction"].start) == FRICTION_MODELS.index("stribeck")
    for name in ("x", "theta", "F"):
        assert float(by_name.get(name, next(v for v in md.modelVariables
                                            if v.name == name)).start) == 0.0


def test_value_references_match_the_c_enum(md):
    text = HEADER.read_text()
    body = text[text.index("typedef enum {"):text.index("} ValueReference;")]
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    enum: dict[str, int] = {}
    nxt = 0
    for item in (i.strip() for i in body.split("{", 1)[1].split(",")):
        if not item:
            continue
        name, _, val = item.partition("=")
        nxt = int(val) if val.strip() else nxt
        enum[name.strip()[3:]] = nxt
        nxt += 1
    for v in md.modelVariables:
        key = v.name.replace("der(", "der_").rstrip(")")
        assert enum[key] == v.valueReference, v.name


# ---- simulation ---------------------------------------------------------------------


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_simulate_fmu_open_loop_pendulum_falls(fmu, fmi_type):
    r = fmpy.simulate_fmu(fmu, fmi_type=fmi_type, start_values={"theta": 0.01},
                          stop_time=1.0, output_interval=1e-3, output=list(OUTPUTS))
    theta = r["theta"]
    assert theta[0] == pytest.approx(0.01)
    assert np.all(np.isfinite(r.view(np.float64)))
    assert np.all(np.diff(theta) >= -1e-12)       # falls away from the upright …
    assert theta[-1] > 1.0                         # … and far
    # the slider stays stuck by static friction, so the rod falls about a fixed pivot:
    # small angles θ'' = (3g/4L) θ, θ = θ0 cosh(λt)
    lam = math.sqrt(0.75 * 9.81 / 0.2)
    i = int(0.3 / 1e-3)
    assert theta[i] == pytest.approx(0.01 * math.cosh(lam * 0.3), rel=2e-3)
    assert np.max(np.abs(r["x"])) < 1e-12


def test_cs_and_me_agree(fmu):
    sig = np.array([(0.0, 0.8), (0.1, 0.8), (0.1, 0.0), (0.5, 0.0)],
                   dtype=[("time", float), ("u", float)])
    kw = dict(stop_time=0.5, output_interval=1e-3, input=sig, output=list(STATES))
    cs = fmpy.simulate_fmu(fmu, fmi_type="CoSimulation", **kw)
    me = fmpy.simulate_fmu(fmu, fmi_type="ModelExchange", relative_tolerance=1e-10, **kw)
    t = cs["time"]
    keep = np.r_[me["time"][1:] != me["time"][:-1], True]  # drop pre-event samples
    for name, tol in zip(STATES, (1e-7, 1e-5, 1e-6, 1e-5, 1e-5, 1e-3), strict=True):
        me_n = np.interp(t, me["time"][keep], me[name][keep])
        assert np.max(np.abs(cs[name] - me_n)) < tol, name


# ---- linearisation: eq. (24) --------------------------------------------------------


@pytest.mark.parametrize("coupling", TD_COUPLINGS)
def test_me_jacobian_at_origin_is_eq24(md, unzipped, coupling):
    p = PendulumParams(friction="viscous", td_coupling=coupling)
    inst = Instance(md, unzipped, "me", params=params_of(p))
    inst.init()
    inst.f.enterContinuousTimeMode()
    f = inst.f

    def rhs(x, u):
        f.setReal([inst.vr["u"]], [u])
        full = np.r_[x, x0[6:]]  # the pneumatic states are held with actuator = 0
        f.setContinuousStates((ctypes.c_double * NX)(*full), NX)
        dx = (ctypes.c_double * NX)()
        f.getDerivatives(dx, NX)
        assert np.all(np.array(dx)[6:] == 0.0)
        return np.array(dx)[:6]

    x0 = np.array(continuous_states(f))
    h = 1e-6
    J = np.column_stack([(rhs(h * e, 0.0) - rhs(-h * e, 0.0)) / (2 * h) for e in np.eye(6)])
    dB = (rhs(np.zeros(6), 1e-3) - rhs(np.zeros(6), -1e-3)) / 2e-3
    A, B, _ = linear_model(p)
    np.testing.assert_allclose(J, A, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(dB, B[:, 0], rtol=1e-12)
    assert J[5, 5] == pytest.approx(-2 * 0.68 * 28)  # −38.08, not the printed −38.8
    inst.free()


# ---- friction, end stops, force limit, pressures ------------------------------------


def test_stick_below_breakaway_slip_above(md, unzipped):
    # 0.3 V → F ≈ 18.6 N (peak F + T_D·Ḟ ≈ 25 N) < F_s = 31.2 N: the slider must not move
    inst = Instance(md, unzipped)
    inst.init()
    out = inst.run(800, u=lambda t: 0.3)
    assert np.max(np.abs(out[:, 0])) == 0.0 and np.max(np.abs(out[:, 1])) == 0.0
    assert out[-1, 4] == pytest.approx(0.3 * 62.1, rel=1e-3)
    # static friction balances the whole horizontal load F + T_D·Ḟ (θ stays 0 here)
    np.testing.assert_allclose(out[:, 8], out[:, 4] + 0.037 * out[:, 5], rtol=1e-9, atol=1e-9)
    assert np.all(out[:, 2] == 0.0)
    assert inst.f.getInteger([inst.vr["stuck"]]) == [1]
    inst.free()
    # 0.8 V → F ≈ 50 N > F_s: it breaks away, slides and is held by kinetic friction
    inst = Instance(md, unzipped)
    inst.init()
    out = inst.run(150, u=lambda t: 0.8)
    moving = np.nonzero(np.abs(out[:, 0]) > 0)[0]
    assert 0.02 < out[-1, 0] < 0.25 and out[-1, 1] > 0.0
    k = moving[0]  # breakaway when F + T_D·Ḟ reaches F_s
    F_a = out[k - 1, 4] + 0.037 * out[k - 1, 5]
    assert F_a == pytest.approx(31.2, abs=1.0)
    v = out[-1, 1]
    kinetic = 14.5 + (31.2 - 14.5) * math.exp(-v / 0.02) + 26.0 * v
    assert out[-1, 8] == pytest.approx(kinetic, rel=1e-9)
    inst.free()


def test_slider_sticks_again_when_the_drive_stops(md, unzipped):
    inst = Instance(md, unzipped)
    inst.init()
    out = inst.run(700, u=lambda t: 0.8 if t < 0.1 else 0.0)
    x_end = out[-1, 0]
    assert 0.0 < x_end < 0.25
    late = out[-200:]
    assert np.all(late[:, 0] == x_end) and np.all(late[:, 1] == 0.0)
    assert np.all(np.abs(late[:, 8]) < 31.2)
    inst.free()


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_end_stops_hold(md, unzipped, sign):
    inst = Instance(md, unzipped)
    inst.init()
    out = inst.run(1000, u=lambda t: sign * 3.0)
    hit = np.nonzero(np.abs(out[:, 0]) == 0.25)[0]
    assert hit.size and hit[0] < 600
    after = out[hit[0]:]
    assert np.all(after[:, 0] == sign * 0.25) and np.all(after[:, 1] == 0.0)
    assert inst.f.getInteger([inst.vr["end_stop"]]) == [int(sign)]
    inst.free()


def test_end_stops_are_never_passed_and_released(md, unzipped):
    inst = Instance(md, unzipped, params={"friction": 1})
    inst.init()
    out = inst.run(2000, u=lambda t: 3.0 if (t % 1.0) < 0.5 else -3.0)
    x = out[:, 0]
    assert np.max(np.abs(x)) <= 0.25
    assert np.sum(x == 0.25) > 50 and np.sum(x == -0.25) > 50  # rests at both, leaves both
    inst.free()


def test_force_limit_and_pressures_bounded(md, unzipped):
    p = PendulumParams()
    inst = Instance(md, unzipped, params={"friction": 1})
    inst.init()
    out = inst.run(1500, u=lambda t: 5.0 if (t % 0.5) < 0.25 else -5.0)
    F, pA, pB = out[:, 4], out[:, 6], out[:, 7]
    assert np.max(np.abs(F)) <= p.force_limit * (1 + 1e-12)
    assert np.max(F) == pytest.approx(p.force_limit, rel=1e-9)
    assert np.min(F) == pytest.approx(-p.force_limit, rel=1e-9)
    assert np.all((pA >= p.p_0) & (pA <= p.p_s) & (pB >= p.p_0) & (pB <= p.p_s))
    # the pressures make the acting force F_a = sat(F + T_D·Ḟ), not the state F
    F_a = np.clip(F + p.T_D * out[:, 5], -p.force_limit, p.force_limit)
    np.testing.assert_allclose(out[:, 9], F_a, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(p.A_p * (pA - pB), F_a, atol=1e-9)
    assert np.max(np.abs(F_a - F)) > 10.0  # where the two differ, the pressures follow F_a
    inst.free()


# ---- FMU state --------------------------------------------------------------------


def test_get_set_and_serialized_state_reproduce_a_trajectory(md, unzipped):
    inst = Instance(md, unzipped, start={"theta": 0.02})
    inst.init()
    u = lambda t: 0.9 * math.sin(12 * t)  # noqa: E731
    inst.run(150, u=u)
    state = inst.f.getFMUstate()
    blob = inst.f.serializeFMUstate(state)
    t0 = inst.t
    first = inst.run(400, u=u)
    inst.f.setFMUstate(state)
    inst.t = t0
    second = inst.run(400, u=u)
    assert np.array_equal(first, second)
    restored = inst.f.deSerializeFMUstate(blob)
    inst.f.setFMUstate(restored)
    inst.t = t0
    third = inst.run(400, u=u)
    assert np.array_equal(first, third)
    inst.f.freeFMUstate(state)
    inst.f.freeFMUstate(restored)
    inst.free()


