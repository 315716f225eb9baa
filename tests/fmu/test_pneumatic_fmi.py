"""The pneumatic actuator (actuator = 1) through FMI: FMI 2.0 and 3.0 give the same numbers
(bit-identical co-simulation and model exchange), both validate in fmpy, foreign masters
(libcosim via libcosimpy, Ecos via ecospy) run it and agree with fmpy step by step, bad
parameters are FMI errors that name the parameter, and Initialization Mode shows the
derivatives, outputs and event indicators of the modes the FMU starts in (issue 20, item 7:
FMI 3.0 marks the states reset at events with reinit)."""

from __future__ import annotations

import ctypes
import xml.etree.ElementTree as ET
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Model
from fmpy.validation import validate_fmu

from helpers.ecos import ecos_steps
from helpers.plant_instance import Instance, extracted
from pendhil.fmu import FMU_NAME, fmi3_path, fmu_path

OUT = ["x", "x_dot", "theta", "theta_dot", "p_A", "p_B", "F_a", "F_fr", "spool",
       "p_chamber_A", "p_chamber_B"]
INPUT = np.array(
    [(0.0, 0.8, 0.0), (0.1, 0.8, 0.0), (0.1, -0.3, 0.0), (0.25, -0.3, 0.0),
     (0.25, 3.0, 5.0), (0.45, 3.0, 5.0), (0.45, -5.0, 0.0), (0.7, -5.0, 0.0)],
    dtype=[("time", float), ("u", float), ("F_dist", float)])


@pytest.fixture(scope="module")
def fmu2() -> str:
    return str(fmu_path())


@pytest.fixture(scope="module")
def fmu3() -> str:
    return str(fmi3_path(FMU_NAME)[0])


def test_both_fmus_validate(fmu2, fmu3):
    assert validate_fmu(fmu2) == []
    assert validate_fmu(fmu3) == []


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_fmi3_equals_fmi2_with_the_pneumatic_actuator(fmu2, fmu3, kind):
    """Stick-slip, a reversal, the end stops and the chambers: every output bit-identical."""
    kw = dict(fmi_type=kind, stop_time=0.7, output_interval=1e-3, input=INPUT, output=OUT,
              start_values={"actuator": 1, "theta": 0.004})
    if kind == "ModelExchange":
        kw["relative_tolerance"] = 1e-9
    else:
        kw["step_size"] = 1e-3
    r2 = fmpy.simulate_fmu(fmu2, **kw)
    r3 = fmpy.simulate_fmu(fmu3, **kw)
    assert len(r2) == len(r3) > 600
    for n in OUT:
        assert np.array_equal(r2[n], r3[n]), n
    assert float(np.max(np.abs(r2["x"]))) == pytest.approx(0.25, rel=1e-9)  # a stop
    assert float(np.ptp(r2["p_A"])) > 5e5  # the chambers were worked
    np.testing.assert_array_equal(r2["p_A"], r2["p_chamber_A"])


# ---- foreign masters ----------------------------------------------------------------


def _fmpy_reference(fmu2: str, n: int) -> np.ndarray:
    r = fmpy.simulate_fmu(fmu2, fmi_type="CoSimulation", stop_time=n * 1e-3, step_size=1e-3,
                          output_interval=1e-3,
                          start_values={"actuator": 1, "u": 0.8, "theta": 0.01},
                          output=["x", "theta", "p_A"])
    return np.column_stack([r["x"][1:], r["theta"][1:], r["p_A"][1:]])


def test_libcosim_runs_the_pneumatic_plant_like_fmpy(fmu2):
    cosim = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    n = 300
    ex = cosim.CosimExecution.from_step_size(step_size=1_000_000)  # 1 ms in ns
    plant = ex.add_local_slave(CosimLocalSlave(fmu_path=fmu2, instance_name="plant"))
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(plant)}
    assert ex.integer_initial_value(plant, vr["actuator"], 1)
    assert ex.real_initial_value(plant, vr["u"], 0.8)
    assert ex.real_initial_value(plant, vr["theta"], 0.01)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    got = []
    for _ in range(n):
        assert ex.step(1)
        got.append(obs.last_real_values(plant, [vr["x"], vr["theta"], vr["p_A"]]))
    ref = _fmpy_reference(fmu2, n)
    np.testing.assert_allclose(np.array(got), ref, rtol=1e-12, atol=1e-15)
    assert ref[-1, 0] > 0.01 and ref[-1, 2] > 8e5  # it moved, chamber A filled


def test_ecos_runs_the_pneumatic_plant_like_fmpy(fmu2):
    try:
        from ecospy import EcosSimulation, EcosSimulationStructure
    except (ImportError, OSError) as exc:  # OSError: libtbb12 missing
        pytest.skip(f"ecospy unavailable: {exc}")
    n = 300
    structure = EcosSimulationStructure()
    structure.add_model("plant", fmu2)
    structure.add_parameter_set("pneumatic", {"plant::actuator": 1, "plant::u": 0.8,
                                              "plant::theta": 0.01})

    def actuator_set(sim):
        assert sim.get_integer("plant::actuator") == 1

    got = ecos_steps(lambda: EcosSimulation(structure=structure, step_size=1e-3),
                     "pneumatic", n, ("plant::x", "plant::theta", "plant::p_A"),
                     check=actuator_set)
    np.testing.assert_allclose(np.array(got), _fmpy_reference(fmu2, n), rtol=1e-12,
                               atol=1e-15)


# ---- bad parameters -------------------------------------------------------------------


@pytest.fixture(scope="module")
def md2(fmu2):
    return fmpy.read_model_description(fmu2)


@pytest.fixture(scope="module")
def unzipped2(fmu2):
    yield from extracted(fmu2)


@pytest.mark.parametrize(("values", "named"), [
    ({"V_dead": 0.0}, "V_dead"), ({"V_dead": -1e-6}, "V_dead"),
    ({"p_s": 1e5}, "p_s"), ({"b_cr": 0.0}, "b_cr"), ({"b_cr": 1.0}, "b_cr"),
    ({"r_lam": 0.3}, "r_lam"), ({"r_lam": 1.0}, "r_lam"), ({"b_cr": 0.5, "r_lam": 0.4}, "r_lam"),
    ({"omega_v": 0.0}, "omega_v"), ({"zeta_v": 0.0}, "zeta_v"), ({"leak": -0.001}, "leak"),
    ({"C_valve": 0.0}, "C_valve"), ({"n_poly": 0.99}, "n_poly"), ({"n_poly": 1.41}, "n_poly"),
    ({"T_s": 0.0}, "T_s"), ({"T_s": float("inf")}, "T_s"), ({"p_A_start": -1.0}, "p_A_start"),
    ({"p_B_start": -1.0}, "p_B_start"), ({"actuator": 2}, "actuator"),
    ({"actuator": -1}, "actuator"),
])
@pytest.mark.parametrize("actuator", [0, 1])
def test_bad_pneumatic_parameter_is_an_fmi_error_naming_it(md2, unzipped2, values, named,
                                                           actuator):
    inst = Instance(md2, unzipped2)
    inst.set({"actuator": actuator, **values})
    inst.f.enterInitializationMode()
    with pytest.raises(FMICallException):
        inst.f.exitInitializationMode()
    assert any(named in m for m in inst.texts), inst.texts
    inst.f.freeInstance()


def test_actuator_and_pneumatic_parameters_are_fixed_after_initialisation(md2, unzipped2):
    for name, value in (("actuator", 0), ("V_dead", 1e-5)):
        inst = Instance(md2, unzipped2)
        inst.set({"actuator": 1})
        inst.f.enterInitializationMode()
        inst.f.exitInitializationMode()
        with pytest.raises(FMICallException):
            inst.set({name: value})
        inst.f.freeInstance()


# ---- Initialization Mode (issue 20, item 7) -----------------------------------------


@pytest.mark.parametrize("actuator", [0, 1])
def test_initialization_mode_shows_the_modes_the_fmu_starts_in(md2, unzipped2, actuator):
    """Stribeck friction, the slider at rest with a tilted rod: in Initialization Mode the
    slider is already stuck (der(x_dot) = 0, F_fr the holding force, indicator 1 the
    margin to breakaway), exactly as right after exitInitializationMode."""
    inst = Instance(md2, unzipped2, "me")
    inst.set({"actuator": actuator, "theta": 0.01})
    names = ["der(x_dot)", "der(theta_dot)", "F_fr", "F_a", "p_A", "p_chamber_A",
             "der(p_chamber_A)", "der(spool_dot)"]
    vrs = [inst.vr[n] for n in names]
    z = (ctypes.c_double * 4)()
    x = (ctypes.c_double * 12)()
    inst.f.enterInitializationMode()
    during = inst.f.getReal(vrs)
    inst.f.getEventIndicators(z, 4)
    z_during = list(z)
    inst.f.getContinuousStates(x, 12)
    x_during = list(x)
    inst.f.exitInitializationMode()
    after = inst.f.getReal(vrs)
    inst.f.getEventIndicators(z, 4)
    inst.f.getContinuousStates(x, 12)
    assert during == after
    assert z_during == list(z)
    assert x_during == list(x)
    assert during[0] == 0.0 and abs(during[2]) < 0.01  # stuck: the rail holds the slider
    assert z_during[0] > 31.0  # the breakaway margin F_s − |N_x|
    inst.f.freeInstance()


def test_fmi3_initialization_mode_matches_too(fmu3):
    md = fmpy.read_model_description(fmu3)
    unz = fmpy.extract(fmu3)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU3Model(guid=md.guid, unzipDirectory=unz, modelIdentifier="PneumaticPendulum",
                  instanceName="init3")
    f.instantiate()
    f.setFloat64([vr["theta"]], [0.01])
    names = [vr[n] for n in ("der(x_dot)", "F_fr", "p_B")]
    z = (ctypes.c_double * 4)()
    f.enterInitializationMode()
    during = f.getFloat64(names)
    f.getEventIndicators(z, 4)
    z_during = list(z)
    f.exitInitializationMode()
    assert during == f.getFloat64(names)
    f.getEventIndicators(z, 4)
    assert z_during == list(z)
    assert during[0] == 0.0
    f.terminate()
    f.freeInstance()


def test_fmi3_marks_the_states_reset_at_events_with_reinit(fmu3):
    with zipfile.ZipFile(fmu3) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    reinit = {v.get("name") for v in root.iter("Float64") if v.get("reinit") == "true"}
    # stick / stop: x_dot := 0, x := ±stroke, θ̇ jumps at an impact; force limit: F, Ḟ;
    # the magnetic coupling re-couples: its slip velocity := 0
    assert reinit == {"x", "x_dot", "theta_dot", "F", "F_dot", "coupling_slip_velocity"}
    # FMI 3.0 allows reinit on continuous-time states only: each is some derivative's state
    state_vrs = {v.get("derivative") for v in root.iter("Float64") if v.get("derivative")}
    vr_of = {v.get("name"): v.get("valueReference") for v in root.iter("Float64")}
    assert {vr_of[n] for n in reinit} <= state_vrs


# ---- the Rosenbrock co-simulation solver ------------------------------------------


@pytest.mark.parametrize("actuator", [0, 1])
def test_rosenbrock_solver_agrees_with_dormand_prince_through_events(fmu2, actuator):
    """cs_solver = 1 through stick-slip, a reversal and the stops (the events located the
    same way): the two solvers agree to their tolerance."""
    kw = dict(fmi_type="CoSimulation", stop_time=0.7, output_interval=1e-3, step_size=1e-3,
              input=INPUT, output=["x", "x_dot", "theta", "p_A", "p_B"])
    sv = {"actuator": actuator, "theta": 0.004, "cs_tolerance": 1e-10}
    r0 = fmpy.simulate_fmu(fmu2, start_values=sv, **kw)
    r1 = fmpy.simulate_fmu(fmu2, start_values={**sv, "cs_solver": 1}, **kw)
    for name, tol in (("x", 1e-7), ("x_dot", 1e-5), ("theta", 1e-6), ("p_A", 1.0),
                      ("p_B", 1.0)):
        assert float(np.max(np.abs(r0[name] - r1[name]))) < tol, name
    assert float(np.max(np.abs(r0["x"]))) == pytest.approx(0.25, rel=1e-9)  # a stop


def test_bad_cs_solver_is_an_fmi_error_naming_it(md2, unzipped2):
    inst = Instance(md2, unzipped2)
    inst.set({"cs_solver": 3})
    inst.f.enterInitializationMode()
    with pytest.raises(FMICallException):
        inst.f.exitInitializationMode()
    assert any("cs_solver" in m for m in inst.texts), inst.texts
    inst.f.freeInstance()


@pytest.mark.parametrize("actuator", [0, 1])
def test_rosenbrock_keeps_held_states_exactly(fmu2, actuator):
    """A stuck slider does not creep and the other actuator's states do not move, bit for
    bit, with the implicit solver too (its pivoted solve would leave 1e-16 m of drift)."""
    names = ["x", "x_dot", "F", "F_dot", "p_chamber_A", "p_chamber_B", "spool"]
    r = fmpy.simulate_fmu(fmu2, fmi_type="CoSimulation", stop_time=0.1, step_size=1e-3,
                          output_interval=1e-3, output=names,
                          start_values={"actuator": actuator, "cs_solver": 1, "u": 0.05,
                                        "theta": 0.01})
    held = ["x", "x_dot"] + (["F", "F_dot"] if actuator else ["p_chamber_A", "p_chamber_B",
                                                               "spool"])
    for n in held:
        assert np.all(r[n] == r[n][0]), n
    moving = "p_chamber_A" if actuator else "F"
    assert float(np.ptp(r[moving])) > 0.0  # the actuator itself worked
