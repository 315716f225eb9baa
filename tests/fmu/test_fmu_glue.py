"""The shared FMI 2.0 glue (fmu/src): state nominals declared in the XML and returned by
fmi2GetNominalsOfContinuousStates agree, fmi2SetDebugLogging honours its category list,
a step past fmi2SetupExperiment's stop time is refused. Oracle: the FMI 2.0 standard's
wording of these functions."""

from __future__ import annotations

import ctypes
import shutil

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
)

from helpers.plant_instance import callbacks
from pendhil.fmu import controller_template, fmu_path


@pytest.fixture()
def plant():
    path = str(fmu_path())
    md = fmpy.read_model_description(path)
    unzipped = fmpy.extract(path)
    yield md, unzipped
    shutil.rmtree(unzipped, ignore_errors=True)


def _instance(cls, md, unzipped, messages):
    def log(env, name, status, category, message):
        messages.append((category.decode(), message.decode()))

    cb = callbacks(log)
    f = cls(guid=md.guid, unzipDirectory=unzipped,
            modelIdentifier="PneumaticPendulum", instanceName="glue")
    f.instantiate(callbacks=cb)
    f._test_callbacks = cb  # keep the ctypes callbacks alive
    return f


def test_state_nominals_of_the_xml_are_the_ones_the_fmu_returns(plant):
    md, unzipped = plant
    f = _instance(FMU2Model, md, unzipped, [])
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    got = (ctypes.c_double * 12)()
    f.getNominalsOfContinuousStates(got, 12)
    states = [d.variable.derivative for d in md.derivatives]
    assert [float(s.nominal) for s in states] == list(got) == [0.25, 0.5, 0.1, 1.0, 100.0, 1000.0,
                                                               1e5, 1e5, 1.0, 100.0, 1e-3, 0.1]
    f.terminate()
    f.freeInstance()


def _event_messages(md, unzipped, categories):
    """logEvents messages of a run that sticks and slips, with debug logging set so."""
    messages: list[tuple[str, str]] = []
    f = _instance(FMU2Model, md, unzipped, messages)
    f.setDebugLogging(True, categories)
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    # the slider rests (static friction); a force of 100 N > F_s breaks it away: the
    # event iteration switches the mode and logs it
    x = (ctypes.c_double * 12)()
    f.getContinuousStates(x, 12)
    x[4] = 100.0
    f.setContinuousStates(x, 12)
    f.newDiscreteStates()
    f.terminate()
    f.freeInstance()
    return [m for m in messages if m[0] == "logEvents"]


def test_debug_logging_honours_its_categories(plant):
    md, unzipped = plant
    assert _event_messages(md, unzipped, [])  # all categories
    assert _event_messages(md, unzipped, ["logEvents"])
    assert not _event_messages(md, unzipped, ["logStatusError"])


def test_an_unknown_log_category_is_an_error(plant):
    md, unzipped = plant
    messages: list[tuple[str, str]] = []
    f = _instance(FMU2Slave, md, unzipped, messages)
    with pytest.raises(FMICallException):
        f.setDebugLogging(True, ["logNoSuchThing"])
    assert any("unknown log category logNoSuchThing" in m for _, m in messages)
    f.freeInstance()


def test_a_step_past_the_stop_time_is_refused(plant):
    md, unzipped = plant
    messages: list[tuple[str, str]] = []
    f = _instance(FMU2Slave, md, unzipped, messages)
    f.setupExperiment(startTime=0.0, stopTime=0.002)
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.doStep(0.0, 0.001)
    f.doStep(0.001, 0.001)
    with pytest.raises(FMICallException):
        f.doStep(0.002, 0.001)
    assert any("passes the stop time" in m for _, m in messages)
    with pytest.raises(FMICallException):  # the refusal locked the instance (Error state)
        f.terminate()
    f.freeInstance()


def test_controller_is_co_simulation_only():
    path = str(controller_template())
    md = fmpy.read_model_description(path)
    unzipped = fmpy.extract(path)
    messages: list[tuple[str, str]] = []

    def log(env, name, status, category, message):
        messages.append((category.decode(), message.decode()))

    cb = callbacks(log)
    try:
        f = FMU2Model(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier="StatePIController", instanceName="me")
        with pytest.raises(Exception, match="Failed to instantiate"):
            f.instantiate(callbacks=cb)
        assert any("is a co-simulation FMU" in m for _, m in messages)
        f.freeLibrary()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
