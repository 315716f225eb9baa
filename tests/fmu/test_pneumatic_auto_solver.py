"""cs_solver = 2, the automatic choice (fmu/README.md, Numerics): Dormand-Prince that hands
over to Rosenbrock per communication step while it is held at its stability boundary
(a stiff chamber) and takes over again when the Jacobian's spectral radius allows the
step. Its results are the other two solvers' to their tolerance — in the stiff held case
it runs mostly on Rosenbrock, in a random drive through stops and stick-slip it switches
— and a solver index outside 0..2 is an FMI error naming it."""

from __future__ import annotations

import random

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave

from helpers.plant_instance import Instance

NAMES = ("x", "x_dot", "theta", "p_chamber_A", "p_chamber_B")


def _run(md, unzipped, solver: int, drive, steps: int, **values: float) -> np.ndarray:
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                  modelIdentifier="PneumaticPendulum", instanceName=f"auto{solver}")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.setInteger([vr["actuator"], vr["cs_solver"]], [1, solver])
    for name, value in {"cs_tolerance": 1e-10, **values}.items():
        f.setReal([vr[name]], [value])
    f.enterInitializationMode()
    f.exitInitializationMode()
    out = []
    for k in range(steps):
        f.setReal([vr["u"]], [drive(k * 1e-3)])
        f.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
        out.append(f.getReal([vr[n] for n in NAMES]))
    f.terminate()
    f.freeInstance()
    return np.array(out)


SCALE = np.array([1e-6, 1e-4, 1e-6, 1.0, 1.0])  # m, m/s, rad, Pa, Pa


@pytest.mark.parametrize("case", ["held-5V-small-dead", "random-levels"])
def test_the_automatic_choice_agrees_with_both_solvers(md, unzipped, case):
    if case == "held-5V-small-dead":
        def drive(t):
            return 5.0
        values, steps = {"V_dead": 5e-7}, 400
    else:
        gen = random.Random(3)
        levels = [gen.uniform(-5.0, 5.0) for _ in range(50)]

        def drive(t):
            return levels[int(t / 0.02) % len(levels)]
        values, steps = {"V_dead": 5e-7, "theta": 0.01}, 600
    runs = {s: _run(md, unzipped, s, drive, steps, **values) for s in (0, 1, 2)}
    for other in (0, 1):
        dev = np.max(np.abs(runs[2] - runs[other]) / SCALE)
        assert dev < 1.0, (other, dev)
    assert np.ptp(runs[2][:, 0]) > 0.1  # the slider travelled


def test_a_solver_index_outside_the_three_is_an_error(md, unzipped):
    inst = Instance(md, unzipped)
    inst.set({"cs_solver": 3})
    inst.f.enterInitializationMode()
    with pytest.raises(fmpy.fmi1.FMICallException):
        inst.f.exitInitializationMode()
    assert any("cs_solver" in m and "2 (automatic)" in m for m in inst.texts)
    inst.f.freeInstance()
