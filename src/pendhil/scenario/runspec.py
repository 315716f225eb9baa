"""What a validated scenario is: :class:`Scenario`, its runs (:class:`RunSpec`) and their
parts (controller, estimator, sensors, disturbances), with the vocabulary of their choice
keys. :mod:`.spec` builds them from a scenario's TOML table, checking every key; the
meaning of each field is in its module doc.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from ..control import DEFAULT_KB
from ..plant import PendulumParams

ControllerType = Literal["state-pi", "state-p"]
EstimatorType = Literal["none", "kalman", "luenberger"]
DisturbanceKind = Literal["torque", "force"]
DesignKind = Literal["discrete", "continuous"]
DesignModel = Literal["plant", "paper"]
#: the anti-windup modes of :class:`pendhil.control.StatePI` (``ANTIWINDUP_MODES``)
AntiWindupMode = Literal["none", "clamping", "back-calculation", "tracking"]
#: what a block outputs on a fault input (``pendhil.control.FAULT_OUTPUTS``)
FaultOutputMode = Literal["hold", "safe"]

CONTROLLER_TYPES: tuple[str, ...] = get_args(ControllerType)
ESTIMATOR_TYPES: tuple[str, ...] = get_args(EstimatorType)
DISTURBANCE_KINDS: tuple[str, ...] = get_args(DisturbanceKind)
DESIGNS: tuple[str, ...] = get_args(DesignKind)
DESIGN_MODELS: tuple[str, ...] = get_args(DesignModel)


@dataclass(frozen=True)
class ControllerSpec:
    """How to build the control block (see the module doc for each key)."""

    type: ControllerType = "state-pi"
    poles: tuple[complex, ...] = (-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5, -20)
    member: str = "paper"
    design: DesignKind = "discrete"
    model: DesignModel = "plant"
    at: float = 0.0
    Kp: tuple[float, ...] | None = None
    KI: tuple[float, ...] | None = None
    K: tuple[float, ...] | None = None
    u_limit: float | Literal["valve", "force"] = "force"
    antiwindup: AntiWindupMode = "clamping"
    Kb: float = DEFAULT_KB
    rate_limit: float | None = None
    on_fault: FaultOutputMode = "hold"


@dataclass(frozen=True)
class EstimatorSpec:
    """The state estimator; ``type = "none"`` runs on the FMU's true state."""

    type: EstimatorType = "none"
    poles: tuple[complex, ...] = (-40, -45, -50, -55, -60, -65)
    force_noise: float = 20.0
    torque_noise: float = 0.05
    actuator_noise: float = 2000.0


@dataclass(frozen=True)
class SensorSpec:
    """Quantisation steps and noise of the measured y = [x, θ, F] (SI).

    ``wire``: the sensors are the ones on the CAN wire (``resolution = "wire"``): the
    co-simulation quantises exactly like the virtual rig (``cosim.rig.WireSensors``) and
    ``resolution`` holds the wire's steps from the DBC
    (:func:`pendhil.can.contract.wire_resolution`), for the Kalman filter's R.
    """

    resolution: tuple[float, float, float] = (0.0, 0.0, 0.0)
    noise: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 1
    wire: bool = False


@dataclass(frozen=True)
class Disturbance:
    """A rectangular pulse on the FMU's ``tau_dist`` (torque) or ``F_dist`` (force) input."""

    kind: DisturbanceKind
    t: float
    duration: float
    amplitude: float


@dataclass(frozen=True)
class RunSpec:
    """One simulation run: the base tables with the run's overrides applied."""

    label: str
    plant: PendulumParams
    x0: tuple[float, float, float, float, float, float]
    controller: ControllerSpec
    estimator: EstimatorSpec
    sensors: SensorSpec
    disturbances: tuple[Disturbance, ...]

    def u_limit(self) -> float:
        """The controller's symmetric output limit, V."""
        lim = self.controller.u_limit
        if lim == "valve":
            return self.plant.u_max
        if lim == "force":
            return self.plant.u_force_limit
        return float(lim)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: the common settings and one or more runs."""

    name: str
    description: str
    duration: float
    ts: float
    runs: tuple[RunSpec, ...]
    source: str = ""
    path: Path | None = None

    @property
    def steps(self) -> int:
        """Number of controller periods in the run."""
        return int(round(self.duration / self.ts))

    def session_name(self, run: RunSpec) -> str:
        """What a session of ``run`` is named after: ``<scenario>`` for a one-run scenario,
        ``<scenario>-<run label>`` otherwise (the Recorder makes it a file name)."""
        return self.name if len(self.runs) == 1 else f"{self.name}-{run.label}"
