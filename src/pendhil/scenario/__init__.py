"""Scenarios: what a co-simulation or HIL session runs, and the one way a run is built.

:mod:`.spec` reads and validates the TOML (the shipped files are in ``scenarios/``);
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
from .spec import (
    DEFAULT_SCENARIO,
    RunSpec,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
)

__all__ = ["DEFAULT_SCENARIO", "BuiltRun", "DisturbanceSchedule", "EstimatorChoice",
           "RunSpec", "Scenario", "ScenarioError", "build_controller", "build_estimator",
           "build_run", "build_runs", "load_scenario", "metrics_options", "parse_scenario",
           "run_metadata", "shipped_scenarios"]
