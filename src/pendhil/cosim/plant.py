"""The plant FMU in co-simulation: fmpy loads it, the step calls the binary directly.

:class:`FmuPlant` lets fmpy read the model description, extract, instantiate and
initialise the FMU (FMI 2.0 co-simulation; FMI 3.0 through :mod:`.fmi3`), then steps it
by calling ``fmi2SetReal``,
``fmi2DoStep`` and ``fmi2GetReal`` of the loaded shared library through fresh ctypes
function pointers without ``argtypes``, with value-reference and value arrays built once
(3.6 µs per step against 13.8 µs through fmpy's ``FMU2Slave`` methods,
``benchmarks/cosim_step.py``).
Used by the co-simulation master (:mod:`.master`) and by the CAN VirtualRig; the native
loop steps the instance itself from :meth:`FmuPlant.step_path`, then :meth:`FmuPlant.stepped`.

Units are SI as in :class:`pendhil.plant.PendulumParams`; inputs ``u`` (V relative to the
valve neutral), ``F_dist`` (N on the slider), ``tau_dist`` (N·m on the pendulum).
"""

from __future__ import annotations

import ctypes
import functools
import logging
import math
import shutil
import struct
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..fmu import FmuError, fmu_path
from ..plant import ENUM_PARAMETERS, PendulumParams
from .archive import check_archive
from .fmi2 import (
    StepPath,
    call_error,
    fmi2_calls,
    fmi2_library,
    logging_callbacks,
    status_name,
)
from .fmi3 import Fmi3Slave
from .signals import MappedFmu, SignalMapError

log = logging.getLogger(__name__)

#: Inputs set every step, in this order.
INPUTS = ("u", "F_dist", "tau_dist")
#: Outputs read after every step, in this order (the order of :meth:`FmuPlant.outputs`).
OUTPUTS = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot", "p_A", "p_B", "F_fr")
#: The six states of eq. (22): their start values are the initial state.
STATES = OUTPUTS[:6]
#: Integer parameters given as an index into these name tuples.
_ENUM_PARAMS = ENUM_PARAMETERS


def default_fmu() -> Path:
    """The plant FMU in use (:func:`pendhil.fmu.fmu_path`)."""
    return Path(fmu_path())


@functools.lru_cache(maxsize=8)
def _model_description(path: str, mtime_ns: int, size: int) -> Any:
    import fmpy

    return fmpy.read_model_description(path)


def read_model_description(path: Path) -> Any:
    """The FMU's parsed ``modelDescription.xml`` (fmpy's object), read once per file
    version (cached on path, modification time and size). Raises :class:`FmuError` for a
    missing or unreadable FMU, or one with an unsafe archive entry
    (:func:`pendhil.cosim.archive.check_archive`)."""
    try:
        st = path.stat()
    except OSError:
        raise FmuError(f"plant FMU not found: {path}") from None
    check_archive(path)  # entries that would land outside its directory: refused by name
    try:
        return _model_description(str(path), st.st_mtime_ns, st.st_size)
    except Exception as exc:
        raise FmuError(f"cannot read the model description of {path}: {exc}") from None


class FmuPlant:
    """The pendulum FMU, initialised and ready to step.

    ``params`` (default :class:`PendulumParams`) are written to the FMU's parameters of
    the same names; ``fmu`` is the .fmu path (default ``pendhil.fmu.fmu_path()``), or a
    :class:`~.signals.MappedFmu` (any plant FMU, its variables mapped onto the loop's
    signals with scale and offset; parameters it lacks are not written);
    ``start`` maps state names (``x`` … ``F_dot``) to initial values (the FMU's start
    values otherwise). Raises :class:`FmuError` naming a missing variable before anything
    runs. After a failed FMI call the plant is unusable (``failed`` is True) and every
    further :meth:`step` raises; :meth:`outputs` keeps the last good values.
    """

    def __init__(self, params: PendulumParams | None = None,
                 fmu: str | Path | MappedFmu | None = None,
                 start: Mapping[str, float] | None = None, *, instance_name: str = "plant",
                 tolerance: float | None = None) -> None:
        import fmpy
        from fmpy.fmi2 import FMU2Slave

        self.params = params if params is not None else PendulumParams()
        #: the signal map (None: the loop's names, SI units)
        self.mapped = fmu if isinstance(fmu, MappedFmu) else None
        path = (fmu.path if isinstance(fmu, MappedFmu) else Path(fmu) if fmu is not None
                else default_fmu())
        if not path.is_file():
            raise FmuError(f"plant FMU not found: {path}")
        self.path = path
        md = read_model_description(path)
        if md.coSimulation is None:
            raise FmuError(f"{path} does not support co-simulation (FMI 2.0 CS needed)")
        if md.fmiVersion not in ("2.0", "3.0"):
            raise FmuError(f"{path} is FMI {md.fmiVersion}; FMI 2.0 or 3.0 is needed")
        self.model_description = md
        self._vars = {v.name: v for v in md.modelVariables}
        for name in INPUTS + OUTPUTS:
            if not self._lacks(name):
                self._var(name)
        start = dict(start or {})
        for name in start:
            if name not in STATES:
                raise FmuError(f"unknown start value {name!r}: the initial state is "
                               f"given by {STATES}")

        #: messages the FMU logged (newest last), kept for error reports
        self.log: deque[str] = deque(maxlen=50)

        callbacks = self._callbacks = logging_callbacks(self.log)  # kept alive

        self._unzip = Path(fmpy.extract(str(path)))
        self.failed = False
        self._closed = False
        self._tolerance = tolerance
        self._slave: Any = None
        try:
            if md.fmiVersion == "3.0":  # the FMI 3.0 calls behind FMI 2.0 names (.fmi3)
                self._slave = Fmi3Slave(md, str(self._unzip), instance_name, self.log.append)
                self._slave.instantiate()
            else:
                self._slave = FMU2Slave(guid=md.guid, unzipDirectory=str(self._unzip),
                                        modelIdentifier=md.coSimulation.modelIdentifier,
                                        instanceName=instance_name)
                self._slave.instantiate(callbacks=callbacks)
        except Exception as exc:
            msg = self._last_log()
            self._cleanup()
            raise FmuError(f"instantiating {path.name} failed: {exc}{msg}") from None
        self._initialise(start)

    def _initialise(self, start: Mapping[str, float]) -> None:
        """Set up the experiment, write the parameters and start values, initialise and
        bind the fast step path (the instance must be freshly instantiated or reset)."""
        try:
            self._slave.setupExperiment(tolerance=self._tolerance, startTime=0.0)
            self._write_parameters()
            for name, value in start.items():
                self._set_start(name, float(value))
            self._slave.enterInitializationMode()
            self._slave.exitInitializationMode()
        except FmuError:
            self._cleanup()
            self._closed = True
            raise
        except Exception as exc:
            msg = self._last_log()
            self._cleanup()
            self._closed = True
            raise FmuError(f"initialising {self.path.name} failed: {exc}{msg}") from None
        self._build_fast_path()

    def reset(self, params: PendulumParams | None = None,
              start: Mapping[str, float] | None = None) -> None:
        """Start again at t = 0 on the same instance (``fmi2Reset``, then set-up and
        initialisation as in the constructor) with new ``params`` and ``start`` values:
        the run that follows is the run a fresh :class:`FmuPlant` of these arguments
        gives, bit for bit, without loading and instantiating the FMU again. Raises
        :class:`FmuError` when the FMU refuses (the plant is then closed)."""
        if self._closed or self._slave is None:
            raise FmuError("the plant FMU is closed and cannot be reset")
        start = dict(start or {})
        for name in start:
            if name not in STATES:
                raise FmuError(f"unknown start value {name!r}: the initial state is "
                               f"given by {STATES}")
        if params is not None:
            self.params = params
        try:
            self._slave.reset()
        except Exception as exc:
            msg = self._last_log()
            self.close()
            raise FmuError(f"fmi2Reset of {self.path.name} failed: {exc}{msg}") from None
        self.failed = False
        self._initialise(start)

    # ---- set-up helpers ---------------------------------------------------------------
    def _var(self, name: str) -> Any:
        var = self.mapped.var(name) if self.mapped is not None else name
        v = self._vars.get(var)
        if v is None:
            raise FmuError(f"the FMU {self.path.name} has no variable {var!r}")
        return v

    def _lacks(self, name: str) -> bool:
        """An optional loop signal the mapped FMU does not have."""
        return self.mapped is not None and name in self.mapped.missing

    def _scale(self, name: str) -> tuple[float, float]:
        """(scale, offset) of loop signal ``name``: loop = fmu × scale + offset."""
        sig = self.mapped.signals.get(name) if self.mapped is not None else None
        return (1.0, 0.0) if sig is None else (sig.scale, sig.offset)

    def _set_start(self, name: str, value: float) -> None:
        """The start value of state ``name`` (loop units), converted to the FMU's."""
        v = self._var(name)
        scale, offset = self._scale(name)
        fmu_value = (value - offset) / scale
        if self.mapped is not None and v.start is None:
            if value == 0.0:
                return  # nothing to set: the FMU starts where it starts
            raise SignalMapError(f"the FMU {self.path.name}'s {v.name!r} has no start value: "
                                 f"the initial {name} = {value:g} cannot be set")
        self._slave.setReal([v.valueReference], [fmu_value])

    def _write_parameters(self) -> None:
        """Every parameter the FMU has, in two calls (all Real, then all Integer values,
        each in the parameters' order; the FMU takes them before initialisation, so the
        calls' split does not matter, and a reset costs two calls, not one per value)."""
        skipped = []
        reals: tuple[list[int], list[float]] = ([], [])
        ints: tuple[list[int], list[int]] = ([], [])
        for name, value in self.params.as_dict().items():
            if self.mapped is not None and name not in self._vars:
                skipped.append(name)
                continue
            v = self._var(name)
            if name in _ENUM_PARAMS:
                ints[0].append(v.valueReference)
                ints[1].append(_ENUM_PARAMS[name].index(value))
            elif v.type in ("Integer", "Int32"):
                ints[0].append(v.valueReference)
                ints[1].append(int(value))
            else:
                reals[0].append(v.valueReference)
                reals[1].append(float(value))
        if reals[0]:
            self._slave.setReal(*reals)
        if ints[0]:
            self._slave.setInteger(*ints)
        if skipped:
            log.info("the FMU %s has no parameters %s: not written", self.path.name,
                     ", ".join(skipped))

    def _build_fast_path(self) -> None:
        slave = self._slave
        if isinstance(slave, Fmi3Slave):
            self._fn_set, self._fn_get, self._fn_step = slave.fast_calls()
        else:
            lib = fmi2_library(slave)  # fresh pointers
            self._fn_set = lib.fmi2SetReal
            self._fn_get = lib.fmi2GetReal
            self._fn_step = lib.fmi2DoStep
        self._comp = ctypes.c_void_p(slave.component)
        sent = [n for n in INPUTS if not self._lacks(n)]
        self._vr_in = (ctypes.c_uint * len(sent))(*(self._var(n).valueReference for n in sent))
        self._n_in = ctypes.c_size_t(len(sent))
        self._in = (ctypes.c_double * 3)(0.0, 0.0, 0.0)
        #: per sent input (index into inputs, scale, offset); None: inputs sent as they are
        self._in_map: list[tuple[int, float, float]] | None = None
        self._send = self._in
        if sent != list(INPUTS) or any(self._scale(n) != (1.0, 0.0) for n in sent):
            self._in_map = [(INPUTS.index(n), *self._scale(n)) for n in sent]
            self._send = (ctypes.c_double * len(sent))()
        #: the input values [u, F_dist, tau_dist] the next step sends (what set_input sets;
        #: a rig may write one element, e.g. ``inputs[0] = u``)
        self.inputs = self._in
        # a lacking optional output reads x's value reference and becomes NaN (0·v + NaN)
        read = [n if not self._lacks(n) else OUTPUTS[0] for n in OUTPUTS]
        self._vr_out = (ctypes.c_uint * 9)(*(self._var(n).valueReference for n in read))
        self._n_out = ctypes.c_size_t(9)
        self._out = (ctypes.c_double * 9)()
        self._unpack = struct.Struct(f"{len(OUTPUTS)}d").unpack_from
        #: per output (scale, offset); None: the outputs are the loop's values
        self._out_map: list[tuple[float, float]] | None = None
        if self.mapped is not None:
            conv = [(0.0, math.nan) if self._lacks(n) else self._scale(n) for n in OUTPUTS]
            if any(c != (1.0, 0.0) for c in conv):
                self._out_map = conv
        #: the 9 outputs after the last step (a tuple, in OUTPUTS order)
        self.last: tuple[float, ...] = (0.0,) * len(OUTPUTS)
        self._t = ctypes.c_double(0.0)
        self._h = ctypes.c_double(0.0)
        self._true = ctypes.c_int(1)
        self._time = 0.0
        self.steps = 0
        status = self._fn_get(self._comp, self._vr_out, self._n_out, self._out)
        if status > 1:
            raise FmuError(f"fmi2GetReal failed after initialisation ({status_name(status)})"
                           f"{self._last_log()}")
        self.last = self._outputs()

    def _outputs(self) -> tuple[float, ...]:
        """The outputs just read, in the loop's units."""
        if self._out_map is None:
            return self._unpack(self._out)
        return tuple(v * s + o for v, (s, o) in zip(self._out, self._out_map, strict=True))

    def _last_log(self) -> str:
        return f": {self.log[-1]}" if self.log else ""

    # ---- per step ---------------------------------------------------------------------
    @property
    def time(self) -> float:
        """The FMU's time, s (the sum of the steps taken)."""
        return self._time

    def set_input(self, u: float, F_dist: float = 0.0, tau_dist: float = 0.0) -> None:
        """Inputs held over the next :meth:`step`: u (V), F_dist (N), tau_dist (N·m)."""
        inp = self._in
        inp[0] = u
        inp[1] = F_dist
        inp[2] = tau_dist

    def step(self, dt: float) -> None:
        """Advance the FMU by dt seconds and read its outputs.

        Raises :class:`FmuError` (with the FMU's last log message) if a call returns
        fmi2Discard or worse; the plant is then ``failed`` and the outputs stay the last
        good ones.
        """
        if self.failed:
            raise FmuError("the plant FMU failed earlier and cannot step")
        comp = self._comp
        if self._in_map is not None:
            inp, send = self._in, self._send
            for i, (j, s, o) in enumerate(self._in_map):
                send[i] = (inp[j] - o) / s
        status = self._fn_set(comp, self._vr_in, self._n_in, self._send)
        if status > 1:
            self._fail("fmi2SetReal", status)
        self._t.value = self._time
        self._h.value = dt
        status = self._fn_step(comp, self._t, self._h, self._true)
        if status > 1:
            self._fail("fmi2DoStep", status)
        self._time += dt
        self.steps += 1
        status = self._fn_get(comp, self._vr_out, self._n_out, self._out)
        if status > 1:
            self._fail("fmi2GetReal", status)
        self.last = self._unpack(self._out) if self._out_map is None else self._outputs()

    def _fail(self, fn: str, status: int) -> None:
        self.failed = True
        raise FmuError(call_error(fn, status, self._time, self.log))

    def outputs(self) -> tuple[float, ...]:
        """The 9 outputs of the last step, in the order of :data:`OUTPUTS`."""
        return self.last

    def state(self) -> tuple[float, float, float, float, float, float]:
        """The six states x, ẋ, θ, θ̇, F, Ḟ of the last step (eq. 22 order)."""
        return self.last[:6]  # type: ignore[return-value]

    # ---- slow path: any variable by name ----------------------------------------------
    def get(self, name: str) -> float:
        """Value of any Real or Integer variable by name (through fmpy; not per step)."""
        v = self._var(name)
        if v.type in ("Real", "Float64"):
            return float(self._slave.getReal([v.valueReference])[0])
        return float(self._slave.getInteger([v.valueReference])[0])

    def has(self, name: str) -> bool:
        """Whether the FMU has a variable of this name."""
        return name in self._vars

    @property
    def output_count(self) -> int:
        """How many outputs a step reads (:data:`OUTPUTS`, the fast path's array)."""
        return int(self._n_out.value)

    # ---- stepped by another caller (the native loop) -------------------------------------
    def step_path(self) -> StepPath:
        """What :meth:`step` calls, for a caller that steps this instance itself (FMI 2.0
        only; valid while the plant is open). Raises :class:`FmuError` for an FMI 3.0
        plant (its step goes through Python wrappers, not C functions) or a closed one."""
        if self._closed or self._slave is None or isinstance(self._slave, Fmi3Slave):
            raise FmuError(f"{self.path.name}: no FMI 2.0 step path (FMI 3.0 or closed)")
        return StepPath(fmi2_calls(self._slave), tuple(self._vr_in),
                        None if self._in_map is None else tuple(self._in_map),
                        tuple(self._vr_out),
                        None if self._out_map is None else tuple(self._out_map))

    def stepped(self, time: float, steps: int, outputs: tuple[float, ...], *,
                failed: bool) -> None:
        """Take over after another caller stepped this instance through
        :meth:`step_path`: the FMU's time (s), the steps taken since initialisation, the
        outputs read after the last good step (loop units, :data:`OUTPUTS` order).
        ``failed``: one of its calls failed, which leaves the plant failed as a failing
        :meth:`step` does (until :meth:`reset`). The next :meth:`step` continues from there."""
        if len(outputs) != len(OUTPUTS):
            raise ValueError(f"{len(outputs)} outputs, the plant has {len(OUTPUTS)}")
        self._time = time
        self.steps = steps
        self.last = outputs
        self.failed = self.failed or failed

    # ---- life cycle -------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """Whether the instance is gone (:meth:`close`, or a failed initialisation)."""
        return self._closed

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted files (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._slave is not None and not self.failed:
            try:
                self._slave.terminate()
            except Exception:
                pass
        self._cleanup()

    def _cleanup(self) -> None:
        if self._slave is not None:
            try:
                self._slave.freeInstance()
            except Exception:
                pass
            self._slave = None
        shutil.rmtree(self._unzip, ignore_errors=True)

    def __enter__(self) -> FmuPlant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

