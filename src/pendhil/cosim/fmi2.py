"""The FMI 2.0 functions of a loaded FMU instance as C addresses, for a caller in C.

fmpy loads an FMU's binary and instantiates it (``fmpy.fmi2.FMU2Slave``); a caller that
steps the instance itself — :class:`pendhil.cosim.plant.FmuPlant`'s fast path through
ctypes, the native loop (:mod:`.native`) in C — needs the instance and the addresses of
the functions it calls. :func:`fmi2_calls` gives them as :class:`Fmi2Calls`, one way for
the plant and the controller FMU alike; :class:`StepPath` is what a step of the plant
sends and reads. :func:`status_name` and :func:`call_error` word a failed call the same
way wherever it failed.
"""

from __future__ import annotations

import ctypes
import weakref
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

#: every FMU logger callback handed to fmpy's process-wide logger proxy
#: (:func:`logging_callbacks`); a few hundred bytes each, one per instance
_KEEP_ALIVE: list[Any] = []

#: fmi2Status names by value (fmi2OK = 0 … fmi2Pending = 5)
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


def status_name(status: int) -> str:
    """The name of an fmi2Status value ("Error" for 3); an unknown value as its digits."""
    return STATUS[status] if 0 <= status < len(STATUS) else str(status)


def call_error(fn: str, status: int, t: float, messages: Sequence[str]) -> str:
    """The text of a failed FMI call: ``"<fn> returned <status> at t = <t> s"`` (t in s,
    6 decimals), then ``": <message>"`` with the newest message the FMU logged, if any."""
    last = f": {messages[-1]}" if messages else ""
    return f"{fn} returned {status_name(status)} at t = {t:.6f} s{last}"


def logging_callbacks(messages: deque[str]) -> Any:
    """``fmi2CallbackFunctions`` (fmpy's calloc/free) whose logger appends
    ``"[<status>] <message>"`` to ``messages`` while it exists (a late message after that
    has nowhere to go and is dropped). Keep the result alive as long as the instance."""
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    log_ref = weakref.ref(messages)

    def _logger(env: Any, instance: bytes, status: int, category: bytes,
                message: bytes) -> None:
        messages = log_ref()
        if messages is None:  # its owner is gone: a late message has nowhere to go
            return
        messages.append(f"[{status_name(status)}] {message.decode('utf-8', 'replace')}")

    logger_fn = fmi2CallbackLoggerTYPE(_logger)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger_fn
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(callbacks))
    except Exception:  # the proxy only formats variadic messages
        pass
    # fmpy's logger proxy keeps the last logger it was given in one process-wide pointer,
    # which outlives the instance: the C function must stay callable after it is freed
    # (else a later FMU logging through the proxy calls freed memory)
    _KEEP_ALIVE.append(logger_fn)
    return callbacks


def fmi2_library(slave: Any) -> ctypes.CDLL:
    """The binary an ``FMU2Slave`` loaded, with fresh ctypes function pointers (no
    ``argtypes``, no fmpy wrappers): the same library handle, not a second load."""
    return ctypes.CDLL(slave.dll._name, handle=slave.dll._handle)


def _address(fn: Any) -> int:
    return int(ctypes.cast(fn, ctypes.c_void_p).value or 0)


@dataclass(frozen=True)
class Fmi2Calls:
    """One instantiated FMI 2.0 co-simulation FMU as a C caller sees it: the
    ``fmi2Component`` and the addresses of the functions a period calls, each with its
    FMI 2.0 C signature. Valid while the instance lives (until the owner frees it:
    ``FmuPlant.close``, ``ControllerFmu.close``); the owner's Python calls and a C caller
    step the same instance, so only one of them may step it at a time."""

    component: int  #: the fmi2Component (the instance), an address
    set_real: int  #: fmi2SetReal(c, vr[], n, value[])
    get_real: int  #: fmi2GetReal(c, vr[], n, value[])
    do_step: int  #: fmi2DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint)
    set_boolean: int  #: fmi2SetBoolean(c, vr[], n, value[])
    get_integer: int  #: fmi2GetInteger(c, vr[], n, value[])


def fmi2_calls(slave: Any) -> Fmi2Calls:
    """The :class:`Fmi2Calls` of an instantiated ``fmpy.fmi2.FMU2Slave``."""
    lib = fmi2_library(slave)
    return Fmi2Calls(component=int(slave.component), set_real=_address(lib.fmi2SetReal),
                     get_real=_address(lib.fmi2GetReal), do_step=_address(lib.fmi2DoStep),
                     set_boolean=_address(lib.fmi2SetBoolean),
                     get_integer=_address(lib.fmi2GetInteger))


@dataclass(frozen=True)
class StepPath:
    """What one step of :class:`~pendhil.cosim.plant.FmuPlant` does, for a caller that
    steps the instance itself (``FmuPlant.step_path``): ``fmi2SetReal`` of the inputs
    sent, ``fmi2DoStep``, ``fmi2GetReal`` of the outputs read.

    Loop values and the FMU's are related by loop = fmu × scale + offset. ``in_map``
    None: the three inputs (u, F_dist, tau_dist) are sent as they are, in that order;
    else one (index into those three, scale, offset) per value sent, which is
    (input − offset) / scale. ``out_map`` None: the outputs read are the loop's values;
    else one (scale, offset) per output ((0, NaN): an output the FMU lacks, read from
    x's reference and made NaN)."""

    calls: Fmi2Calls
    vr_in: tuple[int, ...]  #: value references of the inputs sent, in sending order
    in_map: tuple[tuple[int, float, float], ...] | None
    vr_out: tuple[int, ...]  #: value references of the outputs read (OUTPUTS order)
    out_map: tuple[tuple[float, float], ...] | None


__all__ = ["STATUS", "Fmi2Calls", "StepPath", "call_error", "fmi2_calls", "fmi2_library",
           "logging_callbacks", "status_name"]
