"""``StatePIController.fmu`` with a scenario's design: gains as start values, design in the
description.

:func:`design_of` builds the run's control block exactly as ``pendhil sim`` does
(:func:`controller_parameters` reads every number from that block) and
:func:`write_controller_fmu` writes a copy of
the controller FMU template (:func:`pendhil.fmu.controller_template`) whose
``modelDescription.xml`` start values and ``resources/start_values.txt`` are the block's
values printed with ``%.17g`` (they parse back to the same doubles), so the FMU runs the
design whether or not an importer sets start values.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from ..control import Estimator, StateP, StatePI
from ..control.blocks import ANTIWINDUP_MODES
from . import start_values
from .output import ExportError, atomic_output, output_path

if TYPE_CHECKING:
    from ..scenario import RunSpec, Scenario

log = logging.getLogger(__name__)

FMU_FILE = "StatePIController.fmu"
START_VALUES = start_values.FILE
__all__ = ["ExportError"]  # raised here, defined in .output


@dataclasses.dataclass(frozen=True)
class ControllerDesign:
    """What an exported controller FMU holds: its start values and the design's record."""

    #: FMU variable name -> start value (float, int or bool)
    parameters: dict[str, float | int | bool]
    #: scenario, run, controller type, design, poles, member, plant … (JSON-able)
    record: dict[str, Any]


_fmt = start_values.fmt


def controller_parameters(block: StatePI | StateP) -> dict[str, float | int | bool]:
    """The FMU start values that make the FMU the same block as ``block``.

    A :class:`StateP` (u = −K x) becomes Kp = −K, KI = 0 with anti-windup "none": the
    same products and sums (the integrator term adds 0), so the outputs are equal.
    """
    if isinstance(block, StatePI):
        kp, ki, aw, kb, w0 = block.Kp, block.KI, block.antiwindup, block.Kb, block.w
    else:
        kp, ki, aw, kb, w0 = tuple(-v for v in block.K), (0.0,) * block.n, "none", 100.0, 0.0
    if len(kp) != 6:
        raise ExportError(f"the controller FMU feeds back 6 states, the block has {len(kp)}")
    params: dict[str, float | int | bool] = {}
    params.update({f"Kp[{i + 1}]": float(v) for i, v in enumerate(kp)})
    params.update({f"KI[{i + 1}]": float(v) for i, v in enumerate(ki)})
    params.update(Ts=block.ts, u_min=block.u_min, u_max=block.u_max,
                  rate_limit=0.0 if block.rate_limit is None else block.rate_limit,
                  Kb=kb, u_safe=block.u_safe, w0=w0, w_reset=0.0,
                  antiwindup=ANTIWINDUP_MODES.index(aw),
                  on_fault=0 if block.on_fault == "hold" else 1, bumpless=False)
    return params


def scenario_run(scenario_name: str | None,
                 run_label: str | None) -> tuple[Scenario, RunSpec]:
    """(Scenario, RunSpec): the named run of the scenario (default: its first run)."""
    from ..scenario import load_scenario

    scenario = load_scenario(scenario_name)
    if run_label is None:
        return scenario, scenario.runs[0]
    for run in scenario.runs:
        if run.label == run_label:
            return scenario, run
    raise ExportError(f"scenario {scenario.name!r} has no run {run_label!r} "
                      f"(runs: {', '.join(r.label for r in scenario.runs)})")


ESTIMATORS: tuple[Literal["kalman", "luenberger"], ...] = ("kalman", "luenberger")


def estimator_parameters(est: Estimator) -> dict[str, float | int | bool]:
    """The FMU start values that put ``est`` inside the controller FMU (estimator = 1).

    The matrices are the very floats the Python observer multiplies with (its premultiplied
    rows), so the FMU's estimate is bit-identical.
    """
    if est.n != 6 or est.C.shape[0] != 3:
        raise ExportError(f"the FMU's observer has 6 states and y = [x, theta, F]; this one "
                          f"has {est.n} states and {est.C.shape[0]} outputs")
    # the observer's own premultiplied tuples: the exact floats its update() multiplies with
    rows = {"Phi": est.phi_rows, "M": est.m_rows, "Ad": est.ad_rows, "Cpinv": est.c_pinv_rows}
    vecs = {"Gam": est.gamma, "Bd": est.bd, "x_hat0": est.x0}
    params: dict[str, float | int | bool] = {"estimator": 1,
                                             "init_from_first": bool(est.init_from_first)}
    for name, mat in rows.items():
        for i, row in enumerate(mat):
            params.update({f"{name}[{i + 1},{j + 1}]": float(v) for j, v in enumerate(row)})
    for name, vec in vecs.items():
        params.update({f"{name}[{i + 1}]": float(v) for i, v in enumerate(vec)})
    return params


def design_of(scenario_name: str | None, run_label: str | None,
              estimator: str | None = None) -> ControllerDesign:
    """The controller of one run of a scenario (default: the first run) as FMU values;
    with ``estimator`` ("kalman" or "luenberger", the run's estimator settings otherwise)
    the observer goes inside the FMU and its inputs x, theta, F are the measurements."""
    # the one place a run's block and estimator are built
    from ..scenario import build_controller, build_estimator

    scenario, run = scenario_run(scenario_name, run_label)
    block, info = build_controller(run, scenario.ts)
    record: dict[str, Any] = {"scenario": scenario.name, "run": run.label, **info,
                              "plant": dataclasses.asdict(run.plant)}
    if estimator is not None:
        if estimator not in ESTIMATORS:
            raise ExportError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
        kind = next(e for e in ESTIMATORS if e == estimator)  # the Literal of the name
        spec = dataclasses.replace(run.estimator, type=kind)
        est = build_estimator(dataclasses.replace(run, estimator=spec), scenario.ts).estimator
        assert est is not None
        record["estimator"] = dataclasses.asdict(spec)
        params = {**controller_parameters(block), **estimator_parameters(est)}
        return ControllerDesign(params, record)
    if run.estimator.type != "none":
        log.warning("run %r uses a %s estimator: the exported controller takes the six "
                    "states as inputs (the estimator is not inside the FMU)", run.label,
                    run.estimator.type)
        record["estimator_not_included"] = run.estimator.type
    return ControllerDesign(controller_parameters(block), record)


def _description(record: dict[str, Any]) -> str:
    parts = [f"pendhil state-PI controller (pendhil.control.StatePI), scenario "
             f"{record['scenario']!r}, run {record['run']!r}: {record['type']}"]
    if record.get("source") == "design":
        parts.append(f"design {record['design']}, poles {record.get('poles')}"
                     + (f", member {record['member']}" if "member" in record else ""))
    else:
        parts.append("explicit gains")
    parts.append(f"anti-windup {record.get('antiwindup')}, output limit +-{record['u_limit']} V")
    if "estimator" in record:
        parts.append(f"{record['estimator']['type']} estimator inside: inputs x, theta, F are "
                     "the measurements y")
    plant = ", ".join(f"{k}={v}" for k, v in record["plant"].items())
    parts.append(f"plant PendulumParams({plant})")
    return "; ".join(parts)


def controller_template(fmi: int = 2) -> Path:
    """The controller FMU template (zero gains) of FMI version ``fmi`` (2 or 3)."""
    from ..fmu import CONTROLLER_FMU_NAME, controller_template, fmi3_path

    if fmi == 2:
        return controller_template()
    if fmi == 3:
        return fmi3_path(CONTROLLER_FMU_NAME)[0]
    raise ExportError(f"--fmi must be 2 or 3, got {fmi!r}")


def write_controller_fmu(design: ControllerDesign, out: str | os.PathLike[str],
                         template: str | os.PathLike[str] | None = None, *,
                         fmi: int = 2, force: bool = False) -> Path:
    """Write the designed FMU (FMI ``fmi``, from ``template`` if given) to ``out`` (a file
    path, or a directory for ``StatePIController.fmu``: :func:`.output.output_path`;
    an existing file only with ``force``); written whole or not at all. Returns its path."""
    src = Path(template) if template is not None else controller_template(fmi)
    target = output_path(out, FMU_FILE, force=force)
    record = json.dumps(design.record, indent=2, default=str) + "\n"
    with atomic_output(target) as tmp:
        start_values.write_fmu(src, tmp, design.parameters,
                               description=_description(design.record),
                               extra={"documentation/design.json": record.encode()})
    log.info("wrote %s", target)
    return target

