"""Scenarios: what a co-simulation or HIL session runs, and the one way a run is built.

:mod:`.spec` validates a scenario table (:mod:`.checks` the single values) into the types
of :mod:`.runspec` (:class:`Scenario`, :class:`RunSpec` …), :mod:`.load`
finds and reads the TOML files (the shipped ones are in ``scenarios/``);
:mod:`.build` turns a run into its controller, estimator, disturbance schedule, metrics
options and session metadata, once, for ``pendhil sim`` and ``pendhil hil`` alike.
"""

from .build import (
    BuiltRun,
    DisturbanceSchedule,
    EstimatorChoice,
    build_controller,
    build_estimator,
    build_run,
    build_runs,
    metrics_options,
    run_metadata,
)
from .checks import ScenarioError
from .load import DEFAULT_SCENARIO, load_scenario, shipped_scenarios
from .runspec import RunSpec, Scenario
from .spec import parse_scenario

__all__ = ["DEFAULT_SCENARIO", "BuiltRun", "DisturbanceSchedule", "EstimatorChoice",
           "RunSpec", "Scenario", "ScenarioError", "build_controller", "build_estimator",
           "build_run", "build_runs", "load_scenario", "metrics_options", "parse_scenario",
           "run_metadata", "shipped_scenarios"]
