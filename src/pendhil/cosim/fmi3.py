"""An FMI 3.0 co-simulation plant behind the calls :class:`.plant.FmuPlant` makes of an
FMI 2.0 one, so ``pendhil sim --fmu`` takes FMI 3.0 plants (pendhil's own
``fmi3/PneumaticPendulum.fmu`` or any FMU with the same variables).

:class:`Fmi3Slave` wraps fmpy's ``FMU3Slave`` with the FMI 2.0 method names FmuPlant
calls (``setReal`` → ``fmi3SetFloat64``, ``setInteger`` → ``fmi3SetInt32``,
``setupExperiment`` keeps the tolerance and start time for
``fmi3EnterInitializationMode``); :meth:`Fmi3Slave.fast_calls` gives the three per-step
functions with the FMI 2.0 argument lists (FMI 3.0 adds the value count to get/set and
four result pointers to ``fmi3DoStep``). Only co-simulation without event mode, as the
FMI 2.0 path.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence
from typing import Any

#: fmi3Status → label, like FMI 2.0's
_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal")


class Fmi3Slave:
    """fmpy's FMU3Slave with the FMI 2.0 method names :class:`.plant.FmuPlant` uses."""

    def __init__(self, md: Any, unzip_dir: str, instance_name: str,
                 log: Callable[[str], None]) -> None:
        from fmpy.fmi3 import FMU3Slave

        self._f = FMU3Slave(guid=md.guid, unzipDirectory=unzip_dir,
                            modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=instance_name)
        self._log = log
        self._tolerance: float | None = None
        self._start = 0.0

    @property
    def dll(self) -> Any:
        return self._f.dll

    @property
    def component(self) -> Any:
        return self._f.component

    def instantiate(self) -> None:
        def message(env: Any, status: int, category: bytes, text: bytes) -> None:
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            self._log(f"[{label}] {text.decode('utf-8', 'replace')}")

        self._f.instantiate(logMessage=message)

    def setupExperiment(self, tolerance: float | None = None, startTime: float = 0.0) -> None:
        self._tolerance, self._start = tolerance, startTime

    def enterInitializationMode(self) -> None:
        self._f.enterInitializationMode(tolerance=self._tolerance, startTime=self._start)

    def exitInitializationMode(self) -> None:
        self._f.exitInitializationMode()

    def setReal(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        self._f.setFloat64(list(vrs), list(values))

    def getReal(self, vrs: Sequence[int]) -> list[float]:
        return list(self._f.getFloat64(list(vrs)))

    def setInteger(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        self._f.setInt32(list(vrs), list(values))

    def getInteger(self, vrs: Sequence[int]) -> list[int]:
        return list(self._f.getInt32(list(vrs)))

    def reset(self) -> None:
        self._f.reset()

    def terminate(self) -> None:
        self._f.terminate()

    def freeInstance(self) -> None:
        self._f.freeInstance()

    def fast_calls(self) -> tuple[Callable[..., int], Callable[..., int], Callable[..., int]]:
        """(set, get, step) with FMI 2.0's arguments: set(c, vr, n, values),
        get(c, vr, n, values), step(c, t, h, no_prior); each returns the fmi3Status."""
        lib = ctypes.CDLL(self._f.dll._name, handle=self._f.dll._handle)  # fresh pointers
        set3, get3, step3 = lib.fmi3SetFloat64, lib.fmi3GetFloat64, lib.fmi3DoStep
        flags = [ctypes.c_int(0) for _ in range(3)]  # fmi3Boolean is a C bool: 1 byte used
        last = ctypes.c_double(0.0)
        refs = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]

        def set_(c: Any, vr: Any, n: Any, values: Any) -> int:
            return int(set3(c, vr, n, values, n))

        def get_(c: Any, vr: Any, n: Any, values: Any) -> int:
            return int(get3(c, vr, n, values, n))

        def step_(c: Any, t: Any, h: Any, no_prior: Any) -> int:
            return int(step3(c, t, h, no_prior, *refs))

        return set_, get_, step_
