"""FMU state in the shared glue, FMI 2.0 and 3.0 (both standards, "FMU state"): a state
taken before an error can be restored after it (a master that rolls back and retries), the
run from it is the run from before, bit for bit; a serialized state carries a checksum,
so one changed byte is refused instead of restored as another state."""

from __future__ import annotations

import ctypes
import shutil

import fmpy
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
)
from fmpy.fmi3 import FMU3Slave, fmi3Byte, fmi3FMUState

from helpers.plant_instance import callbacks
from pendhil.fmu import FMU_NAME, fmi3_path, fmu_path


@pytest.fixture(params=[2, 3])
def plant(request):
    path = str(fmu_path() if request.param == 2 else fmi3_path(FMU_NAME)[0])
    md = fmpy.read_model_description(path)
    unzipped = fmpy.extract(path)
    cls = FMU2Slave if request.param == 2 else FMU3Slave
    f = cls(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="PneumaticPendulum",
            instanceName="state")
    if request.param == 2:
        f._test_callbacks = callbacks()  # kept alive with the instance
        f.instantiate(callbacks=f._test_callbacks)
    else:
        f.instantiate()
    if request.param == 2:
        f.setupExperiment(startTime=0.0)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    set_real = f.setReal if request.param == 2 else f.setFloat64
    get_real = f.getReal if request.param == 2 else f.getFloat64
    set_real([vr["theta"]], [0.02])
    f.enterInitializationMode()
    f.exitInitializationMode()
    yield request.param, f, vr, set_real, get_real
    f.terminate()
    f.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)


def _run(f, vr, set_real, get_real, t0: float, n: int) -> list[list[float]]:
    out = []
    names = [vr[k] for k in ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")]
    for k in range(n):
        set_real([vr["u"]], [0.5 * (-1) ** (k // 20)])
        f.doStep(t0 + k * 1e-3, 1e-3)
        out.append(get_real(names))
    return out


def test_a_state_from_before_an_error_restores_the_run(plant):
    fmi, f, vr, set_real, get_real = plant
    _run(f, vr, set_real, get_real, 0.0, 50)
    state = f.getFMUstate() if fmi == 2 else f.getFMUState()
    first = _run(f, vr, set_real, get_real, 0.05, 100)
    with pytest.raises(FMICallException):
        set_real([vr["u"]], [float("nan")])  # moves the instance to its error state
    with pytest.raises(FMICallException):
        f.doStep(0.15, 1e-3)  # refused while in the error state
    (f.setFMUstate if fmi == 2 else f.setFMUState)(state)  # allowed: the rollback
    again = _run(f, vr, set_real, get_real, 0.05, 100)
    assert again == first
    (f.freeFMUstate if fmi == 2 else f.freeFMUState)(state)


def _deserialize(fmi: int, f, data: bytes):
    if fmi == 2:
        return f.deSerializeFMUstate(data)
    state = fmi3FMUState()
    buf = ctypes.create_string_buffer(data, size=len(data))
    f.fmi3DeserializeFMUState(f.component, ctypes.cast(buf, ctypes.POINTER(fmi3Byte)),
                              len(data), ctypes.byref(state))
    return state


def test_a_changed_serialized_state_is_refused(plant):
    fmi, f, vr, set_real, get_real = plant
    _run(f, vr, set_real, get_real, 0.0, 30)
    state = f.getFMUstate() if fmi == 2 else f.getFMUState()
    data = (f.serializeFMUstate if fmi == 2 else f.serializeFMUState)(state)
    first = _run(f, vr, set_real, get_real, 0.03, 50)
    for pos in (len(data) // 3, len(data) // 2, len(data) - 9):
        flipped = bytearray(data)
        flipped[pos] ^= 0x10
        with pytest.raises(FMICallException):
            _deserialize(fmi, f, bytes(flipped))
    restored = _deserialize(fmi, f, data)  # the unchanged bytes are accepted
    (f.setFMUstate if fmi == 2 else f.setFMUState)(restored)
    assert _run(f, vr, set_real, get_real, 0.03, 50) == first
