"""What a run is built from, built once per run and used by ``pendhil sim`` and ``pendhil hil``.

:func:`build_run` turns a validated :class:`~.spec.RunSpec` into a :class:`BuiltRun`: the
control block with a description of its gains, the estimator (for the FMU's outputs or for
what the CAN wire carries), the disturbance schedule, the metrics options and the session
metadata. Nothing here knows about FMUs, buses or logs: the co-simulation master and the
HIL session take a ``BuiltRun`` and drive it.
"""

from __future__ import annotations

import bisect
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np

from ..control import Estimator, StateP, StatePI
from ..design import DesignError, UnstablePoleWarning, ackermann, statepi_gains
from ..errors import PendhilError
from ..loop import ControlBlock
from ..plant import (
    ACTUATORS,
    FRICTION_MODELS,
    TD_COUPLINGS,
    PendulumParams,
    equivalent_params,
    linear_model,
)
from .checks import ScenarioError
from .runspec import Disturbance, RunSpec, Scenario
from .wire import wire_resolution

#: Times closer than this (s) count as the same instant when a disturbance edge is
#: compared with a sample time k·ts (which carries rounding of k·ts).
EDGE_TOLERANCE = 1e-12


class DisturbanceSchedule:
    """The run's rectangular pulses as piecewise-constant inputs (F_dist N, tau_dist N·m).

    Change points are 0 and every pulse's start and end; a pulse is on over
    [t, t + duration). ``at(t)`` is the input at sample time t, ``next_change(t)`` the
    first change point after t (``math.inf`` when none): both count a change point within
    :data:`EDGE_TOLERANCE` of t as reached.
    """

    def __init__(self, pulses: Sequence[Disturbance]) -> None:
        self.pulses = tuple(pulses)
        edges = sorted({0.0} | {d.t for d in self.pulses}
                       | {d.t + d.duration for d in self.pulses})
        self.edges: tuple[float, ...] = tuple(edges)
        self.values: tuple[tuple[float, float], ...] = tuple(
            (sum((d.amplitude for d in self.pulses
                  if d.kind == "force" and d.t <= e < d.t + d.duration), 0.0),
             sum((d.amplitude for d in self.pulses
                  if d.kind == "torque" and d.t <= e < d.t + d.duration), 0.0))
            for e in edges)

    def __bool__(self) -> bool:
        """True when the run has any pulse."""
        return bool(self.pulses)

    def at(self, t: float) -> tuple[float, float]:
        """(F_dist, tau_dist) at time t ≥ 0 (s)."""
        i = bisect.bisect_right(self.edges, t + EDGE_TOLERANCE) - 1
        return self.values[max(i, 0)]

    def next_change(self, t: float) -> float:
        """The first change point later than t (s); ``math.inf`` after the last."""
        i = bisect.bisect_right(self.edges, t + EDGE_TOLERANCE)
        return self.edges[i] if i < len(self.edges) else math.inf


class MetricsOptions(TypedDict):
    """Keyword arguments of :func:`pendhil.metrics.response_metrics` for one run."""

    u_limit: float
    disturbance_times: list[float]
    x_stroke: float


def metrics_options(run: RunSpec) -> MetricsOptions:
    """How a run's response is measured (the same for co-simulation and HIL): the output
    limit (V), the pulse start times (s) and the plant's stroke (m)."""
    return {"u_limit": run.u_limit(), "disturbance_times": [d.t for d in run.disturbances],
            "x_stroke": run.plant.stroke}


def design_params(run: RunSpec) -> PendulumParams:
    """The plant parameters whose eq. (24) the run's gains and estimator are designed on.

    ``controller.model = "plant"`` (default): the plant in use — for the paper actuator
    its own parameters, for the pneumatic one the paper's form fitted to its linearisation
    at ``controller.at`` (m, default 0: mid-stroke; :func:`pendhil.plant.equivalent_params`:
    K_0, Omega_0, zeta, T_D and the consistent coupling). ``"paper"``: the run's
    paper-actuator parameters as given (the appendix's K_0, Omega_0, zeta, T_D), whatever
    the actuator — the paper's own design. Raises :class:`ScenarioError` naming the run
    if the linearisation fails."""
    if run.controller.model == "paper":
        return run.plant
    try:
        return equivalent_params(run.plant, run.controller.at)
    except PendhilError as exc:
        raise ScenarioError(f"run {run.label!r}: linearising the plant: {exc}") from None


def build_controller(run: RunSpec, ts: float) -> tuple[StatePI | StateP, dict[str, Any]]:
    """The control block of a run and a description of its gains (for logs and JSON).

    Gains come from ``pendhil.design`` on the linear model of the run's plant parameters
    (eq. 24) unless given explicitly; ``design = "discrete"`` designs at ts (ZOH, delta
    form) so the block at period ts has the requested poles. Raises :class:`ScenarioError`
    naming the run for a design that fails or places an unstable pole.
    """
    c = run.controller
    dp = design_params(run)
    A, B, _ = linear_model(dp)
    lim = run.u_limit()
    dts = ts if c.design == "discrete" else None
    info: dict[str, Any] = {"type": c.type, "design": c.design, "u_limit": lim,
                            "antiwindup": c.antiwindup if c.type == "state-pi" else "none"}
    if run.plant.actuator == "pneumatic":  # the design model is not the plant: say which
        info.update(model=c.model, model_td_coupling=dp.td_coupling,
                    model_params={k: float(getattr(dp, k))
                                  for k in ("K_0", "Omega_0", "zeta", "T_D")})
        if c.at != 0.0:  # linearised away from mid-stroke
            info["at"] = c.at
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", UnstablePoleWarning)
            if c.type == "state-pi":
                if c.Kp is not None and c.KI is not None:
                    Kp, KI = np.array(c.Kp), np.array(c.KI)
                    info["source"] = "explicit"
                else:
                    res = statepi_gains(A, B, np.array(c.poles), member=c.member, ts=dts)
                    Kp, KI = res.Kp, res.KI
                    info.update(source="design", member=c.member, poles=list(c.poles),
                                poles_achieved=list(res.poles_achieved),
                                p_only_stable=bool(res.p_only_stable))
                info.update(Kp=[float(v) for v in Kp], KI=[float(v) for v in KI])
                block: StatePI | StateP = StatePI(
                    Kp, KI, ts, u_min=-lim, u_max=lim, rate_limit=c.rate_limit,
                    antiwindup=c.antiwindup, Kb=c.Kb, on_fault=c.on_fault)
            else:
                if c.K is not None:
                    K = np.array(c.K)
                    info["source"] = "explicit"
                else:
                    K = ackermann(A, B, np.array(c.poles), ts=dts)
                    info.update(source="design", poles=list(c.poles))
                info["K"] = [float(v) for v in K]
                block = StateP(K, ts, u_min=-lim, u_max=lim, rate_limit=c.rate_limit,
                               on_fault=c.on_fault)
    except (DesignError, UnstablePoleWarning) as exc:
        raise ScenarioError(f"run {run.label!r}: controller: {exc}") from None
    return block, info


@dataclass(frozen=True)
class EstimatorChoice:
    """The estimator a run uses, and why.

    ``estimator`` None: the loop runs on the rig's true state (co-simulation only).
    ``resolution``: the sensor steps of y = [x, θ, F] its noise model assumes (m, rad, N).
    ``note``: what runs, in words (the scenario's type, or why another one runs).
    """

    estimator: Estimator | None
    resolution: tuple[float, ...]
    note: str


def build_estimator(run: RunSpec, ts: float, *, over_can: bool = False) -> EstimatorChoice:
    """The run's estimator at period ts (s).

    In co-simulation (``over_can`` False) the scenario's own: none, Kalman on its sensor
    model, or Luenberger. Over CAN only y = [x, θ, F] is measured, so a scenario whose
    estimator is ``none`` (the full-state assumption) — or a Kalman filter without a
    sensor model — runs with the steady-state Kalman filter for the wire's resolutions.
    The estimator is designed on the same model as the gains (:func:`design_params`).
    Raises :class:`ScenarioError` naming the run when the estimator cannot be designed,
    and for ``none`` on the pneumatic actuator in co-simulation: its "true state" has no
    F, Ḟ (the pneumatic FMU holds them; the paper's force states exist only in the
    linear model), so the loop must estimate them from y = [x, θ, F_a].
    """
    e, s = run.estimator, run.sensors
    if e.type == "none" and not over_can and run.plant.actuator == "pneumatic":
        raise ScenarioError(
            f"run {run.label!r}: estimator.type = 'none' (the true state) needs the force "
            "states F, Ḟ, which the pneumatic actuator does not have; use 'kalman' or "
            "'luenberger' (they estimate the paper's F, Ḟ from y = [x, θ, F_a])")
    dp = design_params(run)
    try:
        if over_can and not (e.type == "luenberger"
                             or (e.type == "kalman" and any(s.resolution))):
            wire = wire_resolution(run.plant.A_p)
            kalman = Estimator.kalman(dp, ts, force_noise=e.force_noise,
                                      torque_noise=e.torque_noise,
                                      actuator_noise=e.actuator_noise,
                                      resolution=wire, noise=s.noise)
            note = ("kalman (the scenario's 'none' needs the full state; CAN carries y)"
                    if e.type == "none" else "kalman (sensor resolution of the wire)")
            return EstimatorChoice(kalman, wire, note)
        if e.type == "none":
            return EstimatorChoice(None, tuple(s.resolution), e.type)
        if e.type == "kalman":
            est = Estimator.kalman(dp, ts, force_noise=e.force_noise,
                                   torque_noise=e.torque_noise,
                                   actuator_noise=e.actuator_noise,
                                   resolution=s.resolution, noise=s.noise)
        else:
            est = Estimator.luenberger(dp, ts, poles=e.poles)
    except ScenarioError:
        raise
    except PendhilError as exc:
        raise ScenarioError(f"run {run.label!r}: estimator: {exc}") from None
    return EstimatorChoice(est, tuple(s.resolution), e.type)


def run_metadata(scenario: Scenario, run: RunSpec, gains: dict[str, Any]) -> dict[str, Any]:
    """The records of a run's MCAP session metadata shared by co-simulation and HIL:
    scenario (with ts), plant parameters, gains at full precision, estimator and sensors
    as the scenario gives them (HIL replaces the last two by what runs over CAN)."""
    plant = run.plant.as_dict()
    plant["friction_index"] = FRICTION_MODELS.index(run.plant.friction)
    plant["td_coupling_index"] = TD_COUPLINGS.index(run.plant.td_coupling)
    plant["actuator_index"] = ACTUATORS.index(run.plant.actuator)
    return {"scenario": {"name": scenario.name, "description": scenario.description,
                         "duration": scenario.duration, "ts": scenario.ts,
                         "run": run.label, "x0": list(run.x0)},
            "plant": plant, "controller": gains,
            "estimator": {"type": run.estimator.type},
            "sensors": {"model": "wire" if run.sensors.wire else "quantiser",
                        "resolution": list(run.sensors.resolution),
                        "noise": list(run.sensors.noise), "seed": run.sensors.seed}}


@dataclass
class BuiltRun:
    """Everything one run needs, built once (:func:`build_run`).

    ``block`` is stateful: one BuiltRun drives one session. :func:`build_run` makes it a
    :class:`~pendhil.control.StatePI` or :class:`~pendhil.control.StateP`; any
    :class:`~pendhil.loop.ControlBlock` may replace it (``dataclasses.replace``).
    """

    scenario: Scenario
    run: RunSpec
    ts: float
    block: ControlBlock
    gains: dict[str, Any]
    estimation: EstimatorChoice
    schedule: DisturbanceSchedule
    metrics: MetricsOptions

    @property
    def estimator(self) -> Estimator | None:
        """The estimator the loop uses (None: the rig's true state)."""
        return self.estimation.estimator

    def metadata(self) -> dict[str, Any]:
        """The session metadata records of :func:`run_metadata`."""
        return run_metadata(self.scenario, self.run, self.gains)


def build_run(scenario: Scenario, run: RunSpec, *, ts: float | None = None,
              over_can: bool = False) -> BuiltRun:
    """Controller, estimator, disturbance schedule and metrics options of one run at
    period ``ts`` (default: the scenario's). Raises :class:`ScenarioError` naming the run
    before anything runs."""
    period = scenario.ts if ts is None else ts
    block, gains = build_controller(run, period)
    return BuiltRun(scenario=scenario, run=run, ts=period, block=block, gains=gains,
                    estimation=build_estimator(run, period, over_can=over_can),
                    schedule=DisturbanceSchedule(run.disturbances),
                    metrics=metrics_options(run))


def build_runs(scenario: Scenario) -> list[BuiltRun]:
    """Every run of the scenario built before any starts: a bad pole set in the last
    ``[[runs]]`` override is reported before the first run writes anything."""
    return [build_run(scenario, run) for run in scenario.runs]
