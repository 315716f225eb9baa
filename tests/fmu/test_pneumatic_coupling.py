"""The plant FMU's magnetic coupling (F_hold, m_piston; docs/pneumatic-model.md, "The
magnetic coupling"), against independent answers: a slider held at its stop decouples
when the cylinder force reaches F_hold (the held slider does not accelerate, so the
coupling carries F_a itself); a slip dissipates exactly F_hold × the slip distance
(energy bookkeeping of slider, piston, rod and chambers); the slipping FMU's derivatives
are the numpy model's (src/pendhil/plant/coupling.py); a coupling that never slips
changes nothing, to the bit."""

from __future__ import annotations

import fmpy
import numpy as np
import pytest

from helpers.plant_instance import Instance
from helpers.pneumatic_doc import Plant
from pendhil.fmu import fmu_path
from pendhil.plant import PendulumParams
from pendhil.plant import coupling as cp
from pendhil.plant.sets import COUPLINGS

STATES = ("x", "x_dot", "theta", "theta_dot", "p_chamber_A", "p_chamber_B", "spool",
          "spool_dot", "coupling_offset", "coupling_slip_velocity")


def test_a_coupling_that_never_slips_changes_nothing_to_the_bit(md, unzipped):
    """F_hold far above any force: the run equals the rigid one (F_hold = 0) exactly —
    the coupling's states stay 0 and take no part in the step-size control."""
    runs = []
    for f_hold in (0.0, 1e9):
        plant = Plant(md, unzipped, F_hold=f_hold, theta=0.02, cs_tolerance=1e-9)
        for k in range(300):
            plant.step(1e-3, u=0.4 * np.sin(20.0 * k * 1e-3))
        runs.append(plant.get("x", "x_dot", "theta", "theta_dot", "p_chamber_A",
                              "p_chamber_B", "coupling_offset", "coupling_slip_velocity"))
        assert plant.decoupled() == 0
        plant.close()
    assert runs[0].tolist() == runs[1].tolist()
    assert runs[0][-2:].tolist() == [0.0, 0.0]


def test_a_held_slider_decouples_when_the_cylinder_force_reaches_f_hold(md, unzipped):
    """The slider pushed against the −x stop by 150 N; the valve ramped open towards +x
    (10 bar: the cylinder can make 162 N). Held, the slider does not accelerate, so the
    coupling carries the cylinder force itself: it lets go at F_a = F_hold = 137 N, the
    piston runs ahead (+x) and the slider stays at the stop (137 − 150 N keeps it there)."""
    f_hold = COUPLINGS["zagreb-fsb"].F_hold
    plant = Plant(md, unzipped, F_hold=f_hold, x=-0.25, friction=2)
    h, before = 1e-4, None
    for k in range(40000):
        fa_prev = plant.get("F_a")[0]
        plant.step(h, u=min(5.0, 1.0 * k * h), F_dist=-150.0)
        if plant.decoupled():
            before = fa_prev
            break
    assert before is not None, "never decoupled"
    fa_after, f_k = plant.get("F_a", "F_coupling")
    assert before < f_hold <= fa_after + 1e-9
    assert fa_after - before < 0.2  # the force's change in one 0.1 ms step bounds the error
    assert f_k == f_hold  # slipping, it transmits its holding force
    for _ in range(200):  # 20 ms of slip
        plant.step(h, u=5.0, F_dist=-150.0)
    x, d, w = plant.get("x", "coupling_offset", "coupling_slip_velocity")
    assert plant.decoupled() == 1 and x == -0.25
    assert d > 1e-4 and w > 0.0
    plant.close()


def _pulse_run(md, unzipped):
    """A sliding slider (0.3 m/s, friction off, valve closed and leak-free) hit by a
    −1000 N, 5 ms push; a heavy piston (0.3 kg) makes the coupling slip."""
    p = PendulumParams(actuator="pneumatic", friction="off", leak=0.0)
    c = cp.MagneticCoupling(F_hold=137.0, m_piston=0.3)
    plant = Plant(md, unzipped, friction=0, leak=0.0, x_dot=0.3, cs_tolerance=1e-11,
                  **c.fmu_parameters())
    return p, c, plant


def test_a_slip_dissipates_f_hold_times_the_slip_distance(md, unzipped):
    p, c, plant = _pulse_run(md, unzipped)
    h = 1e-4
    s0 = plant.get(*STATES)
    x0 = s0[0]
    slipped = False
    for _ in range(50):
        plant.step(h, F_dist=-1000.0)
        slipped = slipped or plant.decoupled() != 0
    x_end_pulse = plant.get("x")[0]
    for _ in range(500):  # until it holds again (later the gas spring loads it anew)
        plant.step(h)
        if not plant.decoupled():
            break
    s1 = plant.get(*STATES)
    assert slipped and plant.decoupled() == 0  # it slipped, and holds again
    d = s1[8]
    assert d > 1e-4 and s1[9] == 0.0
    work = -1000.0 * (x_end_pulse - x0)  # the push's work on the slider
    loss = c.F_hold * d  # the slip went one way only: ∫|w| dt = d
    dE = cp.energy(s1, p, c) - cp.energy(s0, p, c)
    assert dE == pytest.approx(work - loss, abs=1e-6 * abs(loss))
    assert loss > 1e-3  # the slip's share is far above the tolerance
    plant.close()


def test_the_slipping_fmu_has_the_numpy_models_derivatives(md, unzipped):
    p, c, plant = _pulse_run(md, unzipped)
    for _ in range(20):
        plant.step(1e-4, F_dist=-1000.0)
    slip = plant.decoupled()
    assert slip == 1
    state = plant.get(*STATES)
    fmu_der = plant.get(*(f"der({n})" for n in STATES))
    ours = cp.derivatives(state, 0.0, p, c, slip, F_dist=-1000.0)
    np.testing.assert_allclose(fmu_der, ours, rtol=1e-12, atol=1e-9)
    assert plant.get("F_coupling")[0] == c.F_hold
    plant.close()


@pytest.mark.parametrize("values, match", [
    ({"F_hold": -1.0}, "F_hold"),
    ({"F_hold": 137.0, "m_piston": 0.91}, "m_piston"),
    ({"m_piston": 0.0}, "m_piston"),
])
def test_coupling_parameters_outside_physics_are_fmi_errors(md, unzipped, values, match):
    inst = Instance(md, unzipped)
    inst.set(values)
    inst.f.enterInitializationMode()
    with pytest.raises(fmpy.fmi1.FMICallException):
        inst.f.exitInitializationMode()
    assert any(match in m for m in inst.texts), inst.texts
    inst.f.freeInstance()


def _pulse_table() -> np.ndarray:
    t = np.array([0.0, 0.02, 0.02, 0.025, 0.025, 0.2])
    f = np.array([0.0, 0.0, -1000.0, -1000.0, 0.0, 0.0])
    return np.array(list(zip(t, f, strict=True)), dtype=[("time", float), ("F_dist", float)])


COUPLED_OUT = ["x", "x_dot", "p_chamber_A", "coupling_offset", "coupling_slip_velocity",
               "F_coupling", "decoupled"]
PULSE_START = {"actuator": 1, "friction": 0, "leak": 0.0, "x_dot": 0.3, "F_hold": 137.0,
               "m_piston": 0.3}


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_fmi3_equals_fmi2_through_a_slip(kind):
    from pendhil.fmu import FMU_NAME, fmi3_path

    kw = dict(fmi_type=kind, stop_time=0.2, output_interval=1e-4, input=_pulse_table(),
              output=COUPLED_OUT, start_values=PULSE_START)
    if kind == "ModelExchange":
        kw["relative_tolerance"] = 1e-9
    else:
        kw["step_size"] = 1e-4
    r2 = fmpy.simulate_fmu(str(fmu_path()), **kw)
    r3 = fmpy.simulate_fmu(str(fmi3_path(FMU_NAME)[0]), **kw)
    for n in COUPLED_OUT:
        assert np.array_equal(r2[n], r3[n]), n
    assert set(np.unique(r2["decoupled"])) >= {0, 1}  # it slipped
    assert float(np.max(r2["coupling_offset"])) > 1e-3


def test_model_exchange_slips_as_co_simulation_does():
    """fmpy's CVode through the FMU's events (indicator 4, the re-coupling's w := 0)
    against the internal solver: the slip and its offset agree."""
    kw = dict(stop_time=0.2, output_interval=1e-4, input=_pulse_table(),
              output=COUPLED_OUT, start_values=PULSE_START)
    cs = fmpy.simulate_fmu(str(fmu_path()), fmi_type="CoSimulation", step_size=1e-4, **kw)
    me = fmpy.simulate_fmu(str(fmu_path()), fmi_type="ModelExchange",
                           relative_tolerance=1e-10, **kw)
    t_cs, t_me = cs["time"], me["time"]
    x_me = np.interp(t_cs, t_me, me["x"])
    d_me = np.interp(t_cs, t_me, me["coupling_offset"])
    assert np.max(np.abs(x_me - cs["x"])) < 1e-7  # measured 2.7e-9 m
    assert np.max(np.abs(d_me - cs["coupling_offset"])) < 1e-7  # measured 1.2e-9 m
    assert set(np.unique(me["decoupled"])) == {-1, 0, 1}  # slips both ways
    assert float(np.max(cs["coupling_offset"])) > 1e-3
