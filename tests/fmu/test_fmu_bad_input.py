"""The plant FMU refuses bad parameters and inputs with a message naming them, moves to
its error state on a failed call, and keeps its invariants under a random drive; its
small-signal response follows eq. (24); its archive has the documentation entry point."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from helpers.plant_instance import (
    INPUTS,
    Instance,
    params_of,
)
from pendhil.fmu import fmu_path
from pendhil.plant import (
    PendulumParams,
    linear_model,
)

# ---- bad parameters and inputs --------------------------------------------------------

BAD = [
    ({"m_s": -0.91}, "m_s"), ({"m_p": 0.0}, "m_p"), ({"L": 0.0}, "L"),
    ({"A_p": -1e-4}, "A_p"), ({"V_0": 0.0}, "V_0"), ({"p_s": 1e5}, "p_s"),
    ({"p_0": 0.0}, "p_0"), ({"K_0": 0.0}, "K_0"), ({"Omega_0": -28.0}, "Omega_0"),
    ({"zeta": 0.0}, "zeta"), ({"T_D": -0.01}, "T_D"), ({"F_c": 40.0}, "F_c"),
    ({"b": -1.0}, "b"), ({"v_s": 0.0}, "v_s"), ({"delta": 0.0}, "delta"),
    ({"g": float("nan")}, "g"), ({"K_v": float("inf")}, "K_v"), ({"stroke": 0.0}, "stroke"),
    ({"u_max": -5.0}, "u_max"), ({"F_s": -1.0}, "F_s"), ({"friction": 3}, "friction"),
    ({"td_coupling": -1}, "td_coupling"), ({"cs_tolerance": 0.0}, "cs_tolerance"),
    ({"x": 0.3}, "x="), ({"F": 200.0}, "F="), ({"theta": float("nan")}, "theta"),
]


@pytest.mark.parametrize("kind", ["cs", "me"])
@pytest.mark.parametrize(("values", "named"), BAD, ids=[b[1] for b in BAD])
def test_bad_parameter_is_rejected_with_a_message(md, unzipped, kind, values, named):
    inst = Instance(md, unzipped, kind, params=values)
    inst.f.enterInitializationMode()
    with pytest.raises(FMICallException) as err:
        inst.f.exitInitializationMode()
    assert "status 3" in str(err.value)  # fmi2Error
    errors = [m for s, m in inst.messages if s == 3]
    assert errors and named in errors[-1], inst.messages
    with pytest.raises(FMICallException):  # and it stays refused, no NaN comes out
        inst.f.getReal([inst.vr["x"]])
    inst.free()


def test_nan_input_is_rejected_and_the_instance_is_in_error(md, unzipped):
    """A refused set leaves the instance in its error state (as the Reference-FMUs do):
    no further step or read, only fmi2Reset (back to instantiated) or freeing."""
    inst = Instance(md, unzipped)
    inst.init()
    inst.step(u=0.5)
    assert np.all(np.isfinite(inst.get()))
    with pytest.raises(FMICallException):
        inst.f.setReal([inst.vr["u"]], [float("nan")])
    assert any(s == 3 and "finite" in m for s, m in inst.messages)
    _assert_in_error(inst)
    inst.free()


def _assert_in_error(inst):
    """Every further call is refused with 'an earlier call failed'; fmi2Reset recovers."""
    n = len(inst.messages)
    with pytest.raises(FMICallException):
        inst.f.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
    with pytest.raises(FMICallException):
        inst.f.getReal([inst.vr["x"]])
    with pytest.raises(FMICallException):
        inst.f.setReal([inst.vr["u"]], [0.1])
    assert all("an earlier call failed" in m for _, m in inst.messages[n:])
    assert len(inst.messages) == n + 3
    inst.f.reset()
    inst.f.setupExperiment(startTime=0.0)
    inst.init()
    inst.t = 0.0
    inst.step(u=0.1)
    assert np.all(np.isfinite(inst.get()))


@pytest.mark.parametrize("call", ["get-unknown", "set-unknown", "set-fixed", "set-output",
                                  "get-integer-unknown"])
def test_failed_get_or_set_moves_to_the_error_state(md, unzipped, call):
    inst = Instance(md, unzipped)
    inst.init()
    inst.step(u=0.2)
    with pytest.raises(FMICallException):
        if call == "get-unknown":
            inst.f.getReal([999])
        elif call == "set-unknown":
            inst.f.setReal([999], [1.0])
        elif call == "set-fixed":  # a fixed parameter after initialisation
            inst.f.setReal([inst.vr["m_s"]], [1.0])
        elif call == "set-output":  # a calculated output
            inst.f.setReal([inst.vr["p_A"]], [1.0])
        else:
            inst.f.getInteger([999])
    _assert_in_error(inst)
    inst.free()


def test_time_mismatch_and_bad_step_are_errors(md, unzipped):
    inst = Instance(md, unzipped)
    inst.init()
    with pytest.raises(FMICallException):
        inst.f.doStep(currentCommunicationPoint=0.5, communicationStepSize=1e-3)
    with pytest.raises(FMICallException):
        inst.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.0)
    assert sum(s == 3 for s, _ in inst.messages) == 2
    inst.free()


@pytest.mark.parametrize("seed", [11, 12])
def test_random_drive_never_breaks_the_invariants(md, unzipped, seed):
    """Square-wave drives across the valve range, torque and force kicks, every friction
    model and coupling: the solver never fails, nothing is NaN, stops and limits hold."""
    rng = np.random.default_rng(seed)
    for friction in range(3):
        inst = Instance(md, unzipped, params={"friction": friction,
                                              "td_coupling": int(rng.integers(0, 2))},
                        start={"theta": float(rng.normal(0, 0.3)),
                               "x": float(rng.uniform(-0.25, 0.25))})
        inst.init()
        u = np.repeat(rng.uniform(-5, 5, 40), rng.integers(5, 100, 40))[:1500]
        for k, uk in enumerate(u):
            kick = k % 97 == 0
            inst.f.setReal([inst.vr[n] for n in INPUTS],
                           [float(uk), float(rng.normal(0, 5)) if kick else 0.0,
                            float(rng.normal(0, 0.01)) if kick else 0.0])
            inst.f.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
            inst.t += 1e-3
            o = inst.get()
            assert np.all(np.isfinite(o)) and abs(o[0]) <= 0.25
            assert abs(o[4]) <= PendulumParams().force_limit * (1 + 1e-12)
        inst.free()


def test_small_signal_response_follows_eq24(md, unzipped):
    """Viscous friction, tiny initial tilt and command: the FMU's CS trajectory is the
    linear model's (eq. 24, integrated exactly with scipy's expm) to second order."""
    from scipy.linalg import expm

    p = PendulumParams(friction="viscous")
    x0 = np.array([0.0, 0.0, 1e-4, 0.0, 0.0, 0.0])
    inst = Instance(md, unzipped, params=params_of(p), start={"theta": 1e-4})
    inst.init()
    out = inst.run(300, u=lambda t: 2e-3)
    A, B, _ = linear_model(p)
    M = expm(np.block([[A, B], [np.zeros((1, 7))]]) * 1e-3)
    Ad, Bd = M[:6, :6], M[:6, 6]
    x, lin = x0, []
    for _ in range(300):
        x = Ad @ x + Bd * 2e-3
        lin.append(x)
    lin = np.array(lin)
    scale = np.max(np.abs(lin), axis=0)
    assert np.max(np.abs(out[:, :6] - lin) / scale) < 1e-6  # measured 2.9e-8


def test_archive_has_the_fmi_documentation_entry_point():
    """FMI 2.0 §2.3: tools open documentation/index.html; the full README sits beside it."""
    import zipfile


    names = set(zipfile.ZipFile(fmu_path()).namelist())
    assert {"documentation/index.html", "documentation/README.md",
            "modelDescription.xml", "sources/model.c"} <= names
