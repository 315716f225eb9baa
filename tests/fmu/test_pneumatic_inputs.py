"""The plant FMU's inputs out of bounds (issue 20 item 8; fmu/README.md, Interface): a
non-finite input is an error where it is set, naming it; an absurd one (|u| > 100 u_max,
|F_dist| > 1e5 N, |tau_dist| > 1e4 N·m) is clamped to its bound with a warning status
and a logged warning — and a clamped valve command runs exactly as a full one."""

from __future__ import annotations

import ctypes
import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi3 import FMU3Slave

from helpers.plant_instance import Instance
from pendhil.fmu import FMU_NAME, fmi3_path

BOUNDS = {"u": 100.0 * 5.0, "F_dist": 1e5, "tau_dist": 1e4}


def _set_raw(inst: Instance, name: str, value: float) -> int:
    """fmi2SetReal's own status (fmpy raises on errors only)."""
    vr = (ctypes.c_uint * 1)(inst.vr[name])
    val = (ctypes.c_double * 1)(value)
    return inst.f.fmi2SetReal(inst.f.component, vr, 1, val)


def _running(md, unzipped) -> Instance:
    inst = Instance(md, unzipped)
    inst.set({"actuator": 1, "friction": 1})
    inst.f.enterInitializationMode()
    inst.f.exitInitializationMode()
    return inst


@pytest.mark.parametrize("name", list(BOUNDS))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_an_absurd_input_is_clamped_with_a_warning(md, unzipped, name, sign):
    inst = _running(md, unzipped)
    assert _set_raw(inst, name, sign * 1e308) == 1  # fmi2Warning
    assert inst.f.getReal([inst.vr[name]]) == [sign * BOUNDS[name]]
    assert any("beyond its documented bound" in m and f"{inst.vr[name]}" in m
               for m in inst.texts), inst.texts
    inst.f.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert all(math.isfinite(v) for v in inst.f.getReal([inst.vr["x"], inst.vr["theta"]]))
    # at the bound itself: accepted as it is, no warning
    n = len(inst.texts)
    assert _set_raw(inst, name, sign * BOUNDS[name]) == 0
    assert len(inst.texts) == n
    inst.f.freeInstance()


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_input_is_an_error_naming_it(md, unzipped, value):
    inst = _running(md, unzipped)
    with pytest.raises(fmpy.fmi1.FMICallException, match="status 3"):  # fmi2Error
        _set_raw(inst, "F_dist", value)
    assert any("must be finite" in m and str(inst.vr["F_dist"]) in m for m in inst.texts)
    inst.f.freeInstance()


def test_a_clamped_valve_command_runs_exactly_as_a_full_one(md, unzipped):
    runs = []
    for u in (1e308, 5.0):
        inst = _running(md, unzipped)
        for k in range(100):
            _set_raw(inst, "u", u)
            inst.f.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
        runs.append(inst.f.getReal([inst.vr[n] for n in ("x", "p_chamber_A", "p_chamber_B")]))
        inst.f.freeInstance()
    assert runs[0] == runs[1]
    assert runs[0][0] > 0.01  # it moved


def test_fmi3_clamps_with_a_warning_too():
    path = str(fmi3_path(FMU_NAME)[0])
    md3 = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md3.modelVariables}
    f = FMU3Slave(guid=md3.guid, unzipDirectory=fmpy.extract(path),
                  modelIdentifier="PneumaticPendulum", instanceName="clamp3")
    f.instantiate()
    f.enterInitializationMode()
    f.exitInitializationMode()
    status = f.fmi3SetFloat64(f.component, (ctypes.c_uint * 1)(vr["F_dist"]), 1,
                              (ctypes.c_double * 1)(-1e300), 1)
    assert status == 1  # fmi3Warning
    assert np.array(f.getFloat64([vr["F_dist"]])).tolist() == [-1e5]
    f.terminate()
    f.freeInstance()
