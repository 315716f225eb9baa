"""The co-simulation master: FMU plant + ControlLoop at the controller's period Ts.

Per period k (t_k = k·Ts): the disturbance inputs for [t_k, t_k+1) are set,
:meth:`ControlLoop.tick` reads the plant's outputs at t_k, estimates, computes u_k, writes
it and records the tick — plant state, measurement, estimate, controller output — in one
recorder call, then the FMU advances by Ts with u_k held (zero-order hold, the same
timing as the rig). A failing FMU call stops the run cleanly: what was computed up to
then is returned and recorded, the session is closed with status "error".
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control import Estimator, StateP, StatePI
from ..errors import PendhilError
from ..loop import FLAG_SATURATED, THETA_FALL, ControlLoop
from ..plant import FRICTION_MODELS, TD_COUPLINGS, linear_model
from .plant import INPUTS, OUTPUTS, FmuError, FmuPlant
from .rig import FmuRig, SensorModel, WireSensors
from .scenarios import RunSpec, Scenario, ScenarioError

#: The run stops once |θ| exceeds this (rad): the pendulum has fallen (the one threshold,
#: :data:`pendhil.loop.THETA_FALL`, also the metrics' ``fell_at`` and the HIL watchdog's).
FALL_STOP = THETA_FALL


@dataclass
class RunResult:
    """Arrays and summary of one run (t has N samples; X is N×6 in eq. 22 order)."""

    label: str
    t: NDArray[np.float64]
    X: NDArray[np.float64]
    u: NDArray[np.float64]
    u_req: NDArray[np.float64]
    w: NDArray[np.float64]
    flags: NDArray[np.int64]
    outputs: NDArray[np.float64]  # N×9, the FMU outputs in OUTPUTS order
    xhat: NDArray[np.float64] | None
    u_limit: float
    status: str  # "ok" | "fell" | "error"
    message: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    log_path: Path | None = None
    gains: dict[str, Any] = field(default_factory=dict)
    dropped: int = 0


def build_controller(run: RunSpec, ts: float) -> tuple[StatePI | StateP, dict[str, Any]]:
    """The control block of a run and a description of its gains (for logs and JSON).

    Gains come from ``pendhil.design`` on the linear model of the run's plant parameters
    (eq. 24) unless given explicitly; ``design = "discrete"`` designs at ts (ZOH, delta
    form) so the 1 kHz block has the requested poles.
    """
    from ..design import DesignError, UnstablePoleWarning, ackermann, statepi_gains

    c = run.controller
    A, B, _ = linear_model(run.plant)
    lim = run.u_limit()
    dts = ts if c.design == "discrete" else None
    info: dict[str, Any] = {"type": c.type, "design": c.design, "u_limit": lim,
                            "antiwindup": c.antiwindup if c.type == "state-pi" else "none"}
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


def build_estimator(run: RunSpec, ts: float) -> Estimator | None:
    """The run's estimator (None: the loop runs on the FMU's true state)."""
    e = run.estimator
    if e.type == "none":
        return None
    if e.type == "kalman":
        return Estimator.kalman(run.plant, ts, force_noise=e.force_noise,
                                torque_noise=e.torque_noise, actuator_noise=e.actuator_noise,
                                resolution=run.sensors.resolution, noise=run.sensors.noise)
    return Estimator.luenberger(run.plant, ts, poles=e.poles)


def check_fmu(scenario: Scenario, fmu: str | Path | None = None) -> Path:
    """Check before any run that the FMU has every variable the scenario needs.

    Returns the FMU path. Raises :class:`FmuError` naming the first missing variable.
    """
    import fmpy

    from .plant import _default_fmu

    path = Path(fmu) if fmu is not None else _default_fmu()
    if not path.is_file():
        raise FmuError(f"plant FMU not found: {path}")
    try:
        md = fmpy.read_model_description(str(path))
    except Exception as exc:
        raise FmuError(f"cannot read the model description of {path}: {exc}") from None
    names = {v.name for v in md.modelVariables}
    for run in scenario.runs:
        needed = list(INPUTS) + list(OUTPUTS) + list(run.plant.as_dict())
        for name in needed:
            if name not in names:
                raise FmuError(f"scenario {scenario.name!r}: the FMU {path.name} has no "
                               f"variable {name!r}")
    return path


def _pulses(run: RunSpec) -> list[tuple[float, float, float]]:
    """Change points (t, F_dist, tau_dist) of the disturbance inputs, sorted."""
    edges = sorted({0.0} | {d.t for d in run.disturbances}
                   | {d.t + d.duration for d in run.disturbances})
    out = []
    for t in edges:
        F = sum(d.amplitude for d in run.disturbances
                if d.kind == "force" and d.t <= t < d.t + d.duration)
        tau = sum(d.amplitude for d in run.disturbances
                  if d.kind == "torque" and d.t <= t < d.t + d.duration)
        out.append((t, F, tau))
    return out


def simulate(scenario: Scenario, run: RunSpec, *, fmu: str | Path | None = None,
             recorder: Any = None, progress: Callable[[int], None] | None = None,
             stop_on_fall: bool = True,
             controller: tuple[StatePI | StateP, dict[str, Any]] | None = None) -> RunResult:
    """Run one scenario run on the FMU; never raises for an FMU failure during the run.

    ``recorder`` (a ``pendhil.log.Recorder`` or None) receives plant, measurement,
    estimate, controller and disturbance records and events. ``progress(n)`` is called
    with the number of steps done every 100 steps. ``controller``: the (block, gains) of
    :func:`build_controller` when the caller built it already. Raises :class:`FmuError` /
    :class:`ScenarioError` only before the first step (bad FMU, bad design).

    The arrays of the result are filled in place per step (pre-sized lists, converted to
    numpy once at the end; cheaper per step than numpy item assignment).
    """
    ts = scenario.ts
    n_steps = scenario.steps
    block, gains = controller if controller is not None else build_controller(run, ts)
    est = build_estimator(run, ts)
    start = dict(zip(OUTPUTS[:6], run.x0, strict=True))
    plant = FmuPlant(run.plant, fmu, start)
    sensors: SensorModel | WireSensors = (
        WireSensors(run.plant) if run.sensors.wire
        else SensorModel(run.sensors.resolution, run.sensors.noise, run.sensors.seed))
    rig = FmuRig(plant, sensors=sensors, full_state=est is None,
                 track_force=run.controller.antiwindup == "tracking")
    loop = ControlLoop(rig, block, est, recorder)
    rec = recorder
    changes = _pulses(run)
    ci = 0
    next_change = changes[0][0]
    n_max = n_steps + 1
    rows: list[Any] = [None] * n_max
    us = [0.0] * n_max
    ureq = [0.0] * n_max
    ws = [0.0] * n_max
    fl = [0] * n_max
    xh: list[Any] | None = [None] * n_max if est is not None else None
    nan6 = (math.nan,) * 6
    n = 0  # samples filled
    status, message = "ok", ""
    if rec is not None:
        rec.event(0.0, "info", "start", f"run {run.label!r}: {gains['type']} "
                  f"({gains.get('member', gains.get('source'))}), ts={ts}, "
                  f"{n_steps} steps")
    # the per-step calls bound once (the loop below runs at ~µs per step)
    tick, step = loop.tick, plant.step
    fall = FALL_STOP if stop_on_fall else math.inf
    stop_x = run.plant.stroke - 1e-6  # the end stop (the metrics count it as the fall)
    t_stop: float | None = None
    try:
        for k in range(n_max):
            t = k * ts
            if t >= next_change - 1e-12:
                _, F_d, tau_d = changes[ci]
                rig.disturb(F_d, tau_d)
                if rec is not None:
                    rec.disturbance(t, F_d, tau_d)
                    if k > 0:
                        rec.event(t, "info", "disturbance",
                                  f"F_dist={F_d:g} N, tau_dist={tau_d:g} N·m")
                ci += 1
                next_change = changes[ci][0] if ci < len(changes) else math.inf
            o = plant.last  # the outputs at t: recorded as /plant/state by the tick
            u = tick(t, o)
            rows[k] = o
            us[k] = u
            ureq[k] = block.u_req
            ws[k] = block.w
            fl[k] = block.flags
            if xh is not None:
                xv = loop.x
                xh[k] = nan6 if xv is None else tuple(xv)
            n = k + 1
            if t_stop is None and abs(o[0]) >= stop_x:
                t_stop = t
                if rec is not None:
                    rec.event(t, "warning", "end-stop", f"slider at the end stop, x = {o[0]:g} m")
            if abs(o[2]) > fall:
                status = "fell"
                message = f"|theta| > {FALL_STOP} rad at t = {t:.3f} s"
                if t_stop is not None:
                    message = f"slider at the end stop at t = {t_stop:.3f} s; " + message
                if rec is not None:
                    rec.event(t, "warning", "fell", message)
                break
            if k == n_steps:
                break
            step(ts)
            if progress is not None and k % 100 == 99:
                progress(100)
    except FmuError as exc:
        status, message = "error", str(exc)
        if rec is not None:
            rec.event(plant.time, "error", "fmu", message)
    finally:
        plant.close()
    out = np.array(rows[:n], dtype=float).reshape(-1, len(OUTPUTS))
    t_arr: NDArray[np.float64] = np.arange(n, dtype=np.float64) * ts
    return RunResult(
        label=run.label, t=t_arr, X=out[:, :6].copy(), u=np.array(us[:n]),
        u_req=np.array(ureq[:n]), w=np.array(ws[:n]), flags=np.array(fl[:n], dtype=np.int64),
        outputs=out,
        xhat=None if xh is None else np.array(xh[:n], dtype=float).reshape(-1, 6),
        u_limit=run.u_limit(), status=status, message=message, gains=gains)


def run_metrics(scenario: Scenario, run: RunSpec, res: RunResult) -> dict[str, Any]:
    """``pendhil.log.metrics.response_metrics`` of a run (the one implementation)."""
    from ..log.metrics import response_metrics

    if len(res.t) < 2:
        return {"balanced": False}
    m = response_metrics(res.t, res.X, res.u, u_limit=res.u_limit,
                         disturbance_times=[d.t for d in run.disturbances],
                         x_stroke=run.plant.stroke)
    m["saturated_steps"] = int(np.count_nonzero(res.flags & FLAG_SATURATED))
    return m


def session_metadata(scenario: Scenario, run: RunSpec, gains: dict[str, Any]
                     ) -> dict[str, Any]:
    """Metadata written into a run's MCAP session (scenario, run, plant, gains)."""
    plant = run.plant.as_dict()
    plant["friction_index"] = FRICTION_MODELS.index(run.plant.friction)
    plant["td_coupling_index"] = TD_COUPLINGS.index(run.plant.td_coupling)
    return {"scenario": {"name": scenario.name, "description": scenario.description,
                         "duration": scenario.duration, "ts": scenario.ts,
                         "run": run.label, "x0": list(run.x0)},
            "plant": plant, "controller": gains,
            "estimator": {"type": run.estimator.type},
            "sensors": {"model": "wire" if run.sensors.wire else "quantiser",
                        "resolution": list(run.sensors.resolution),
                        "noise": list(run.sensors.noise), "seed": run.sensors.seed}}


def build_all(scenario: Scenario) -> list[tuple[StatePI | StateP, dict[str, Any]]]:
    """Every run's controller (and estimator) built before any run starts: a bad pole set
    or member in the last ``[[runs]]`` override is reported before the first run writes
    anything. Raises :class:`ScenarioError` naming the run."""
    built = []
    for run in scenario.runs:
        built.append(build_controller(run, scenario.ts))
        try:
            build_estimator(run, scenario.ts)
        except PendhilError as exc:
            raise ScenarioError(f"run {run.label!r}: estimator: {exc}") from None
    return built


def end_record(res: RunResult) -> dict[str, Any]:
    """The session's end-record counts: steps, status and the outcome (``balanced``,
    ``fell_at`` in s or None), read by ``pendhil log list``."""
    m = res.metrics
    fell_at = m.get("fell_at")
    balanced = bool(m.get("balanced", False)) and res.status == "ok"
    if fell_at is None or (isinstance(fell_at, float) and math.isnan(fell_at)):
        fell_at = None if balanced or res.status != "fell" else float(res.t[-1])
    return {"steps": len(res.t), "status": res.status, "balanced": balanced,
            "fell_at": fell_at}


def run_scenario(scenario: Scenario, *, out_dir: str | Path | None = None,
                 fmu: str | Path | None = None, record: bool = True,
                 progress: Callable[[int], None] | None = None) -> list[RunResult]:
    """Every run of the scenario, each recorded into its own MCAP session in ``out_dir``
    (default ``logs/``). The FMU is checked for every needed variable first."""
    fmu_file = check_fmu(scenario, fmu)
    built = build_all(scenario)
    results = []
    for run, ctrl in zip(scenario.runs, built, strict=True):
        rec = None
        gains = ctrl[1]
        if record:
            from ..log import Recorder

            rec = Recorder.create(out_dir, scenario=scenario.session_name(run),
                                  metadata=session_metadata(scenario, run, gains),
                                  attachments={"scenario.toml": scenario.source or ""},
                                  clock="virtual")
        try:
            res = simulate(scenario, run, fmu=fmu_file, recorder=rec, progress=progress,
                           controller=ctrl)
        except BaseException as exc:
            if rec is not None:
                rec.abort(exc)  # keeps what was recorded; the note names the file
            raise
        res.metrics = run_metrics(scenario, run, res)
        if rec is not None:
            res.dropped = int(rec.dropped)
            res.log_path = rec.close(
                status="ok" if res.status != "error" else "error", counts=end_record(res))
        results.append(res)
    return results


def describe(results: Sequence[RunResult]) -> list[dict[str, Any]]:
    """JSON-ready summaries of runs (label, status, metrics, gains, log path)."""
    return [{"label": r.label, "status": r.status, "message": r.message,
             "metrics": r.metrics, "gains": r.gains, "log": r.log_path,
             "dropped_records": r.dropped} for r in results]


class SimulationError(PendhilError):
    """A co-simulation could not start (reported before any step)."""
