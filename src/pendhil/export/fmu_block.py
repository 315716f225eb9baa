"""Drive a ``StatePIController.fmu`` one period at a time from Python (through fmpy).

:class:`ControllerFmu` is the FMU seen as a block: set its parameters, then each
:meth:`ControllerFmu.period` is one ``fmi2DoStep`` of Ts with the inputs of that period
(state x, fault, reset, track with u_applied), after which ``u``, ``u_req``, ``w``,
``flags`` and ``steps`` hold the FMU's outputs. The value arrays are allocated once, so a
period costs a few ctypes calls. The archive's entry names are checked before anything is
extracted (:func:`pendhil.cosim.archive.check_archive`, as for the plant): an FMU whose
entries would land outside the unpack directory is refused with a
:class:`ControllerFmuError`. It is unpacked into a private temporary directory (mode 0700,
files by the umask) that :meth:`ControllerFmu.close` removes.

A step whose sums overflow (absurd inputs such as 1e308) returns fmi2Warning with a
logged message; :attr:`ControllerFmu.warnings` counts them (the last message is in
:attr:`ControllerFmu.messages`).
"""

from __future__ import annotations

import ctypes
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

from ..errors import PendhilError

if TYPE_CHECKING:
    from ..cosim.fmi2 import Fmi2Calls

STATE_INPUTS = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")

_LIBC = ctypes.CDLL(None)
_LIBC.calloc.restype = ctypes.c_void_p
_LIBC.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_LIBC.free.argtypes = [ctypes.c_void_p]


class ControllerFmuError(PendhilError):
    """The controller FMU refused a call (the FMU's logged message is in the text)."""


class ControllerFmu:
    """One co-simulation instance of a controller FMU.

    ``params`` maps variable names (``"Kp[1]"``, ``"Ts"``, ``"antiwindup"``, …) to values
    set before initialisation; everything else keeps the FMU's start values.
    """

    def __init__(self, fmu: str | Path, params: Mapping[str, float | int | bool] | None = None,
                 *, start_time: float = 0.0) -> None:
        import fmpy
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        from ..cosim.archive import check_archive
        from ..fmu import FmuError

        self.messages: list[str] = []
        try:  # entries that would land outside the unpack directory: refused by name
            check_archive(Path(fmu))
        except FmuError as exc:
            raise ControllerFmuError(f"controller FMU: {exc}") from None
        md = fmpy.read_model_description(str(fmu))
        self._dir = fmpy.extract(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        start = [v for v in md.modelVariables if v.name == "Ts"]
        self.ts = float(start[0].start) if start and start[0].start is not None else 1e-3
        self._f = FMU2Slave(guid=md.guid, unzipDirectory=self._dir,
                            modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName="controller")
        def log(env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
            self.messages.append(message.decode(errors="replace"))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_LIBC.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_LIBC.free)
        self._callbacks = cb  # kept alive as long as the instance
        self._closed = False
        #: the steps that returned fmi2Warning (their messages are in ``messages``)
        self.warnings = 0
        self._f.instantiate(callbacks=cb)
        self._f.setupExperiment(startTime=start_time)
        for name, value in (params or {}).items():
            self.set(name, value)
            if name == "Ts":
                self.ts = float(value)
        self._f.enterInitializationMode()
        self._f.exitInitializationMode()
        self.t = start_time
        n_in = len(STATE_INPUTS) + 1
        self._vr_in = (ctypes.c_uint * n_in)(*[self.vr[n] for n in (*STATE_INPUTS, "u_applied")])
        self._v_in = (ctypes.c_double * n_in)()
        self._vr_bool = (ctypes.c_uint * 3)(self.vr["fault"], self.vr["reset"], self.vr["track"])
        self._v_bool = (ctypes.c_int * 3)()
        self._vr_out = (ctypes.c_uint * 3)(self.vr["u"], self.vr["u_req"], self.vr["w"])
        self._v_out = (ctypes.c_double * 3)()
        self._vr_int = (ctypes.c_uint * 2)(self.vr["flags"], self.vr["steps"])
        self._v_int = (ctypes.c_int * 2)()
        self._read()

    def set(self, name: str, value: float | int | bool) -> None:
        """Set one variable by name (parameters before initialisation, tunables any time)."""
        vr, kind = [self.vr[name]], self.types[name]
        if kind == "Real":
            self._f.setReal(vr, [float(value)])
        elif kind == "Integer":
            self._f.setInteger(vr, [int(value)])
        else:
            self._f.setBoolean(vr, [bool(value)])

    def get(self, names: Sequence[str]) -> list[float]:
        """The current values of Real variables by name (e.g. ``"x_hat[3]"``)."""
        return list(self._f.getReal([self.vr[n] for n in names]))

    def period(self, x: Sequence[float], *, u_applied: float = 0.0, fault: bool = False,
               reset: bool = False, track: bool = False) -> float:
        """One fmi2DoStep of Ts with these inputs; returns u (V)."""
        v = self._v_in
        for i in range(6):
            v[i] = x[i]
        v[6] = u_applied
        b = self._v_bool
        b[0], b[1], b[2] = fault, reset, track
        f = self._f
        c = f.component
        try:
            f.fmi2SetReal(c, self._vr_in, 7, v)
            f.fmi2SetBoolean(c, self._vr_bool, 3, b)
            if f.fmi2DoStep(c, self.t, self.ts, 1) == 1:  # fmi2Warning: logged
                self.warnings += 1
        except Exception as exc:  # fmpy raises FMICallException on fmi2Error
            detail = self.messages[-1] if self.messages else str(exc)
            raise ControllerFmuError(f"controller FMU at t={self.t}: {detail}") from None
        self.t += self.ts
        return self._read()

    def calls(self) -> Fmi2Calls:
        """The instance and its FMI 2.0 functions, for a caller that steps it itself (the
        native loop; valid until :meth:`close`). Such a caller advances :attr:`t` with
        its steps; :meth:`period` and it must not step the instance at the same time."""
        from ..cosim.fmi2 import fmi2_calls

        return fmi2_calls(self._f)

    def _read(self) -> float:
        f = self._f
        f.fmi2GetReal(f.component, self._vr_out, 3, self._v_out)
        f.fmi2GetInteger(f.component, self._vr_int, 2, self._v_int)
        self.u, self.u_req, self.w = self._v_out[0], self._v_out[1], self._v_out[2]
        self.flags, self.steps = self._v_int[0], self._v_int[1]
        return self.u

    def close(self) -> None:
        """Terminate and free the instance, remove the unpacked FMU."""
        if not self._closed:
            self._closed = True
            try:
                self._f.terminate()
            except Exception:  # an instance in its error state cannot terminate
                pass
            self._f.freeInstance()
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> ControllerFmu:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
