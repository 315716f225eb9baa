"""The plant FMU driven through fmpy's FMI 2.0 classes, for the FMU tests: its variables'
names, one instance (CS or ME) whose logger keeps the messages, the continuous states,
PendulumParams as FMU parameters."""

from __future__ import annotations

import ctypes
import shutil
from collections.abc import Iterator
from pathlib import Path

import fmpy
import numpy as np
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from pendhil.plant import (
    FRICTION_MODELS,
    TD_COUPLINGS,
    PendulumParams,
)

INPUTS = ("u", "F_dist", "tau_dist")
OUTPUTS = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot", "p_A", "p_B", "F_fr", "F_a")
STATES = OUTPUTS[:6]
#: the pneumatic actuator's states, after the six above in the FMU's state vector
PNEU_STATES = ("p_chamber_A", "p_chamber_B", "spool", "spool_dot")
#: the magnetic coupling's states (docs/pneumatic-model.md), last
COUPLING_STATES = ("coupling_offset", "coupling_slip_velocity")
NX = len(STATES) + len(PNEU_STATES) + len(COUPLING_STATES)
HEADER = Path(__file__).resolve().parents[2] / "fmu" / "PneumaticPendulum" / "config.h"



class Instance:
    """One FMU instance (CS or ME) with a logger that keeps the messages."""

    def __init__(self, md, unzipped, kind="cs", params=None, start=None):
        #: every message the FMU logged, (status, text)
        self.messages: list[tuple[int, str]] = []
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        cls = FMU2Slave if kind == "cs" else FMU2Model
        self.f = cls(guid=md.guid, unzipDirectory=unzipped,
                     modelIdentifier="PneumaticPendulum", instanceName=f"t-{kind}")

        def log(env, name, status, category, message):
            self.messages.append((status, message.decode()))

        cb = callbacks(log)
        self._cb = cb
        self.f.instantiate(callbacks=cb)
        self.f.setupExperiment(startTime=0.0)
        self.set(params or {})
        self.set(start or {})
        self.t = 0.0

    @property
    def texts(self) -> list[str]:
        """The logged messages' texts, in order."""
        return [m for _, m in self.messages]

    def set(self, values):
        for name, value in values.items():
            if self.types[name] == "Integer":
                self.f.setInteger([self.vr[name]], [int(value)])
            else:
                self.f.setReal([self.vr[name]], [float(value)])

    def init(self):
        self.f.enterInitializationMode()
        self.f.exitInitializationMode()

    def get(self, names=OUTPUTS):
        return np.array(self.f.getReal([self.vr[n] for n in names]))

    def step(self, h=1e-3, u=0.0, F_dist=0.0, tau_dist=0.0):
        self.f.setReal([self.vr[n] for n in INPUTS], [u, F_dist, tau_dist])
        self.f.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h
        return self.get()

    def run(self, n, h=1e-3, u=lambda t: 0.0):
        return np.array([self.step(h, u(self.t)) for _ in range(n)])

    def free(self):
        self.f.freeInstance()


def continuous_states(f) -> list[float]:
    x = (ctypes.c_double * NX)()
    f.getContinuousStates(x, NX)
    return list(x)


def params_of(p: PendulumParams) -> dict[str, float | int]:
    d: dict[str, float | int] = {k: v for k, v in p.as_dict().items() if isinstance(v, float)}
    d["friction"] = FRICTION_MODELS.index(p.friction)
    d["td_coupling"] = TD_COUPLINGS.index(p.td_coupling)
    return d


def extracted(fmu: str) -> Iterator[str]:
    """A fixture's body: the folder ``fmpy.extract`` unpacks ``fmu`` into, removed after."""
    d = fmpy.extract(fmu)
    yield d
    shutil.rmtree(d, ignore_errors=True)


def callbacks(log=None) -> fmi2CallbackFunctions:
    """FMI 2.0 callbacks of our own: ``log(env, name, status, category, message)`` as the
    logger (none given: silent), fmpy's calloc and free (libc's). Without fmpy's logger
    proxy: the proxy keeps one global target, which an FmuPlant of an earlier test may
    have pointed at a logger that is gone (a crash the first time an FMU logs through
    fmpy's default callbacks). Keep them alive as long as the instance."""
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(
        log or (lambda env, name, status, category, message: None))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    return cb
