"""Errors of the shared glue are uniform (issue 20, item 8): every refused fmi2DoStep /
fmi3DoStep — a step size ≤ 0, a communication point that is not the FMU's time, a step
past the stop time, the controller's step that is not its period — returns Error and
locks the instance until reset (FMI: after Error only reset, free, or restoring an
earlier state), and a tunable parameter set in step mode is checked as initialisation
checks it (Kb ≤ 0 is refused, not run)."""

from __future__ import annotations

import shutil

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
)
from fmpy.fmi3 import FMU3Slave

from helpers.plant_instance import callbacks
from pendhil.fmu import CONTROLLER_FMU_NAME, FMU_NAME, controller_template, fmi3_path, fmu_path


def _open(which: str, fmi: int, stop: float | None = None):
    if which == "plant":
        path = fmu_path() if fmi == 2 else fmi3_path(FMU_NAME)[0]
    else:
        path = controller_template() if fmi == 2 else fmi3_path(CONTROLLER_FMU_NAME)[0]
    md = fmpy.read_model_description(str(path))
    unz = fmpy.extract(str(path))
    cls = FMU2Slave if fmi == 2 else FMU3Slave
    f = cls(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="err")
    if fmi == 2:
        f._test_callbacks = callbacks()  # kept alive with the instance
        f.instantiate(callbacks=f._test_callbacks)
    else:
        f.instantiate()
    if fmi == 2:
        f.setupExperiment(startTime=0.0, stopTime=stop)
        f.enterInitializationMode()
    else:
        f.enterInitializationMode(startTime=0.0, stopTime=stop)
    f.exitInitializationMode()
    return f, md, unz


def _reinit(f, fmi: int, stop: float | None) -> None:
    f.reset()
    if fmi == 2:
        f.setupExperiment(startTime=0.0, stopTime=stop)
        f.enterInitializationMode()
    else:
        f.enterInitializationMode(startTime=0.0, stopTime=stop)
    f.exitInitializationMode()


BAD_STEPS = {  # (t, h) after one good step of 1 ms from 0
    "h = 0": (1e-3, 0.0),
    "t is not the FMU's time": (5e-3, 1e-3),
    "past the stop time": (1e-3, 0.5),
    "not the controller's period": (1e-3, 2e-3),
}


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("which", ["plant", "controller"])
@pytest.mark.parametrize("case", list(BAD_STEPS))
def test_every_refused_step_locks_until_reset(fmi, which, case):
    if case == "not the controller's period" and which == "plant":
        pytest.skip("the plant takes any step size")
    stop = 0.1
    f, md, unz = _open(which, fmi, stop)
    try:
        f.doStep(0.0, 1e-3)
        t, h = BAD_STEPS[case]
        with pytest.raises(FMICallException):
            f.doStep(t, h)
        with pytest.raises(FMICallException):  # locked: even a good step is refused
            f.doStep(1e-3, 1e-3)
        _reinit(f, fmi, stop)
        f.doStep(0.0, 1e-3)  # usable again
    finally:
        f.freeInstance()
        shutil.rmtree(unz, ignore_errors=True)


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_tuned_kb_is_checked_like_at_initialisation(fmi):
    f, md, unz = _open("controller", fmi)
    vr = {v.name: v.valueReference for v in md.modelVariables}["Kb"]
    set_real = f.setReal if fmi == 2 else f.setFloat64
    try:
        set_real([vr], [50.0])  # a valid tuning is taken
        f.doStep(0.0, 1e-3)
        with pytest.raises(FMICallException):
            set_real([vr], [-5.0])
        with pytest.raises(FMICallException):  # the failed set moved it to the error state
            f.doStep(1e-3, 1e-3)
    finally:
        f.freeInstance()
        shutil.rmtree(unz, ignore_errors=True)
