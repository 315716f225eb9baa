"""FmuPlant: the fast ctypes path against fmpy's own FMU2Slave calls and the linear model."""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest

from pendhil.control import discretize
from pendhil.cosim.plant import INPUTS, OUTPUTS, FmuPlant
from pendhil.fmu import FmuError, fmu_path
from pendhil.plant import PendulumParams, linear_model

TS = 1e-3


def _slave_run(params, n, inputs):
    """The same steps through fmpy's documented FMU2Slave methods (the slow path)."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    path = str(fmu_path())
    md = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = fmpy.extract(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="oracle")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setInteger([vr["friction"]], [1])  # viscous
    s.setReal([vr["theta"]], [0.002])
    s.enterInitializationMode()
    s.exitInitializationMode()
    out = []
    t = 0.0
    for k in range(n):
        s.setReal([vr[name] for name in INPUTS], list(inputs(k)))
        s.doStep(currentCommunicationPoint=t, communicationStepSize=TS)
        t += TS
        out.append(s.getReal([vr[name] for name in OUTPUTS]))
    s.terminate()
    s.freeInstance()
    return np.array(out)


def _inputs(k):
    return (0.05 * math.sin(20 * k * TS), 0.5 if 50 <= k < 60 else 0.0,
            0.002 if 100 <= k < 110 else 0.0)


def test_fast_path_equals_fmpy_slave_methods():
    params = PendulumParams(friction="viscous")
    n = 300
    with FmuPlant(params, start={"theta": 0.002}) as plant:
        fast = []
        for k in range(n):
            plant.set_input(*_inputs(k))
            plant.step(TS)
            fast.append(plant.outputs())
        assert plant.time == pytest.approx(n * TS)
    assert np.array_equal(np.array(fast), _slave_run(params, n, _inputs))


def test_small_signals_follow_the_linear_model():
    """Viscous friction, small u: the FMU's nonlinear plant equals eq. (24) to first order."""
    params = PendulumParams(friction="viscous")
    A, B, _ = linear_model(params)
    Ad, Bd = discretize(A, B, TS)
    x = np.array([0.0, 0.0, 0.001, 0.0, 0.0, 0.0])
    with FmuPlant(params, start={"theta": 0.001}) as plant:
        assert plant.state() == pytest.approx(tuple(x))
        for k in range(200):
            u = 0.05 * math.sin(20 * k * TS)
            plant.set_input(u)
            plant.step(TS)
            x = Ad @ x + Bd[:, 0] * u
        got = np.array(plant.state())
    assert np.allclose(got, x, rtol=2e-3, atol=1e-6)


def test_failed_step_is_reported_and_keeps_last_outputs():
    with FmuPlant(start={"theta": 0.01}) as plant:
        plant.step(TS)
        before = plant.outputs()
        with pytest.raises(FmuError, match="fmi2DoStep returned Error"):
            plant.step(-1.0)
        assert plant.failed and plant.outputs() == before
        with pytest.raises(FmuError, match="failed earlier"):
            plant.step(TS)


def test_missing_file_and_missing_variable_are_named(tmp_path):
    with pytest.raises(FmuError, match="not found"):
        FmuPlant(fmu=tmp_path / "nope.fmu")
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmu_path()) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="tau_dist"', b'name="tau_external"')
            dst.writestr(item, data)
    with pytest.raises(FmuError, match="no variable 'tau_dist'"):
        FmuPlant(fmu=broken)


def test_unknown_start_value_is_rejected():
    with pytest.raises(FmuError, match="unknown start value 'p_A'"):
        FmuPlant(start={"p_A": 1.0})


def test_parameters_reach_the_fmu():
    with FmuPlant(PendulumParams(stroke=0.4, friction="off")) as plant:
        assert plant.get("stroke") == 0.4
        assert plant.get("friction") == 0.0


_LATE_LOGGER = """
import gc, fmpy
from fmpy.fmi2 import FMU2Slave
from pendhil.cosim.plant import FmuPlant
from pendhil.fmu import fmu_path
from pendhil.plant import PendulumParams
path = str(fmu_path())
p = FmuPlant(PendulumParams(), fmu=path)
p.close()
del p
gc.collect()
md = fmpy.read_model_description(path)
s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="later")
s.instantiate(loggingOn=True)  # fmpy's own callbacks, through its logger proxy
s.setupExperiment(startTime=0)
s.setReal([next(v.valueReference for v in md.modelVariables if v.name == "V_dead")], [-1.0])
s.enterInitializationMode()
try:
    s.exitInitializationMode()  # refused: the FMU logs why
except Exception as exc:
    print("refused:", type(exc).__name__)
"""


def test_a_later_fmu_logs_safely_after_a_plant_closed():
    """fmpy's logger proxy keeps the last logger it was given in one process-wide pointer;
    a closed FmuPlant's logger must stay callable (it crashed the process with SIGILL when
    the next FMU logged, before the callback was kept alive)."""
    import os
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _LATE_LOGGER], capture_output=True, text=True,
                       timeout=120, env=os.environ.copy())
    assert r.returncode == 0, r.stderr[-2000:]
    assert "refused: FMICallException" in r.stdout
