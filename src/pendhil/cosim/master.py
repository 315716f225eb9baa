"""The co-simulation master: every run of a scenario on the plant FMU, each recorded.

:func:`prepare` checks the FMU once for every variable the scenario needs and builds
every run (``pendhil.scenario.build_runs``) before anything runs; :func:`run_plan` runs
them (:class:`~.session.SimSession`), each into its own MCAP session, and measures them
(:func:`pendhil.metrics.response_metrics`). :func:`run_scenario` is both in one call.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..fmu import FmuError
from ..loop import FLAG_SATURATED
from ..metrics import response_metrics
from ..scenario import BuiltRun, Scenario, build_runs
from .plant import INPUTS, OUTPUTS, FmuPlant, default_fmu, read_model_description
from .session import DEFAULT_LOOP, LoopKind, RunResult, simulate
from .signals import MappedFmu, parse_map


def map_fmu(fmu: str | Path | None, mapping: str) -> MappedFmu:
    """The plant FMU with ``mapping`` (``--map``, :func:`.signals.parse_map`) checked
    against its model description; raises :class:`.signals.SignalMapError` naming a
    missing, wrongly typed or wrongly caused variable."""
    path = Path(fmu) if fmu is not None else default_fmu()
    return MappedFmu.resolve(path, parse_map(mapping), read_model_description(path))


def check_fmu(scenario: Scenario,
              fmu: str | Path | MappedFmu | None = None) -> Path | MappedFmu:
    """Check before any run that the FMU has every variable the scenario needs.

    Returns the FMU path (a :class:`MappedFmu` as it is: its signals were checked by
    :func:`map_fmu`; here only that it has the disturbance inputs the scenario's pulses
    need and the pressures wire sensors measure). Raises :class:`FmuError` naming the
    first missing variable.
    """
    if isinstance(fmu, MappedFmu):
        for run in scenario.runs:
            lacking = [n for n in ("p_A", "p_B") if n in fmu.missing]
            if run.sensors.wire and lacking:
                raise FmuError(f"scenario {scenario.name!r}, run {run.label!r}: the wire "
                               f"sensors measure F from the chamber pressures; the FMU "
                               f"{fmu.path.name} has no {' or '.join(lacking)} (--map)")
            for d in run.disturbances:
                name = "F_dist" if d.kind == "force" else "tau_dist"
                if name in fmu.missing:
                    raise FmuError(f"scenario {scenario.name!r}, run {run.label!r}: a "
                                   f"{d.kind} pulse needs the input {name!r}, which the FMU "
                                   f"{fmu.path.name} does not have (--map {name}=VAR)")
        return fmu
    path = Path(fmu) if fmu is not None else default_fmu()
    if not path.is_file():
        raise FmuError(f"plant FMU not found: {path}")
    md = read_model_description(path)
    names = {v.name for v in md.modelVariables}
    for run in scenario.runs:
        needed = list(INPUTS) + list(OUTPUTS) + list(run.plant.as_dict())
        for name in needed:
            if name not in names:
                raise FmuError(f"scenario {scenario.name!r}: the FMU {path.name} has no "
                               f"variable {name!r}")
    return path


@dataclass(frozen=True)
class SimPlan:
    """A scenario ready to run: the checked FMU and every run built."""

    scenario: Scenario
    fmu: Path | MappedFmu
    runs: tuple[BuiltRun, ...]


def prepare(scenario: Scenario, fmu: str | Path | MappedFmu | None = None) -> SimPlan:
    """Check the FMU (:func:`check_fmu`) and build every run; raises :class:`FmuError` /
    ``ScenarioError`` naming the problem before anything runs or is written."""
    path = check_fmu(scenario, fmu)
    return SimPlan(scenario, path, tuple(build_runs(scenario)))


def run_metrics(built: BuiltRun, res: RunResult) -> dict[str, Any]:
    """:func:`pendhil.metrics.response_metrics` of a run with the run's metrics options,
    plus ``saturated_steps`` (the streamed metrics of every step for a run longer than its
    session's ``exact_samples``)."""
    if res.streamed is not None:  # decimated arrays: the metrics of every step
        return dict(res.streamed, saturated_steps=res.saturated_steps)
    if len(res.t) < 2:
        return {"balanced": False}
    m = response_metrics(res.t, res.X, res.u, **built.metrics)
    m["saturated_steps"] = int(np.count_nonzero(res.flags & FLAG_SATURATED))
    return m


def end_record(res: RunResult) -> dict[str, Any]:
    """The session's end-record counts: steps, status and the outcome (``balanced``,
    ``fell_at`` in s or None), read by ``pendhil log list``."""
    m = res.metrics
    fell_at = m.get("fell_at")
    balanced = bool(m.get("balanced", False)) and res.status == "ok"
    if fell_at is None or (isinstance(fell_at, float) and math.isnan(fell_at)):
        fell_at = None if balanced or res.status != "fell" else float(res.t[-1])
    return {"steps": max(len(res.t), res.samples), "status": res.status, "balanced": balanced,
            "fell_at": fell_at}


def run_built(scenario: Scenario, built: BuiltRun, *, fmu: str | Path | MappedFmu | None = None,
              out_dir: str | Path | None = None, record: bool = True,
              progress: Callable[[int], None] | None = None, plant: FmuPlant | None = None,
              delay: int = 0, metadata: Mapping[str, Any] | None = None,
              loop: LoopKind = DEFAULT_LOOP) -> RunResult:
    """One built run of ``scenario``, measured (:func:`run_metrics`) and, with ``record``,
    recorded into its own MCAP session in ``out_dir`` (``metadata``: extra records).
    ``plant`` (an open FmuPlant to reuse) and ``delay`` as in :class:`SimSession`, ``loop``
    (native or python) as in :meth:`SimSession.run`."""
    rec = None
    if record:
        from ..log import Recorder  # the MCAP machinery only when recording (start-up)

        rec = Recorder.create(out_dir, scenario=scenario.session_name(built.run),
                              metadata={**built.metadata(), **(metadata or {})},
                              attachments={"scenario.toml": scenario.source or ""},
                              clock="virtual", writer="inline")  # no deadline: in-process
    try:
        res = simulate(built, fmu=fmu, recorder=rec, progress=progress, plant=plant,
                       delay=delay, loop=loop)
    except BaseException as exc:
        if rec is not None:
            rec.abort(exc)  # keeps what was recorded; the note names the file
        raise
    res.metrics = run_metrics(built, res)
    if rec is not None:
        res.dropped = int(rec.dropped)
        res.log_path = rec.close(
            status="ok" if res.status != "error" else "error", counts=end_record(res))
    return res


def run_plan(plan: SimPlan, *, out_dir: str | Path | None = None, record: bool = True,
             progress: Callable[[int], None] | None = None,
             loop: LoopKind = DEFAULT_LOOP) -> list[RunResult]:
    """Every run of the plan, each recorded into its own MCAP session in ``out_dir``
    (default ``logs/``) unless ``record`` is False; ``loop`` as in :func:`run_built`."""
    return [run_built(plan.scenario, built, fmu=plan.fmu, out_dir=out_dir, record=record,
                      progress=progress, loop=loop) for built in plan.runs]


def run_scenario(scenario: Scenario, *, out_dir: str | Path | None = None,
                 fmu: str | Path | None = None, record: bool = True,
                 progress: Callable[[int], None] | None = None,
                 loop: LoopKind = DEFAULT_LOOP) -> list[RunResult]:
    """:func:`prepare` then :func:`run_plan`."""
    return run_plan(prepare(scenario, fmu), out_dir=out_dir, record=record,
                    progress=progress, loop=loop)


def describe(results: Sequence[RunResult]) -> list[dict[str, Any]]:
    """JSON-ready summaries of runs (label, status, metrics, gains, log path)."""
    return [{"label": r.label, "status": r.status, "message": r.message,
             "metrics": r.metrics, "gains": r.gains, "log": r.log_path,
             "dropped_records": r.dropped} for r in results]
