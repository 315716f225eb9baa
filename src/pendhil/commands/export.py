"""``pendhil export controller|system``: the controller as an FMU, the loop as an SSP.

Examples::

    pendhil export controller               # default scenario, first run: ./StatePIController.fmu
    pendhil export controller --scenario saturation --run tracking --out build/
    pendhil export system --scenario default --out pendulum.ssp
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-actions ``controller`` and ``system``."""
    sub = parser.add_subparsers(dest="what", metavar="WHAT", required=True)
    c = sub.add_parser("controller", help="StatePIController.fmu with a scenario's design")
    c.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="shipped scenario name or .toml file (default: the default scenario)")
    c.add_argument("--run", default=None, metavar="LABEL",
                   help="the run whose controller to export (default: the first run)")
    c.add_argument("--estimator", choices=("kalman", "luenberger"), default=None,
                   help="put the observer inside the FMU (with the run's estimator settings): "
                   "its inputs x, theta, F are then the measurements y")
    c.add_argument("--out", default=".", metavar="DIR|FILE",
                   help="output directory (for StatePIController.fmu) or .fmu path (default .)")
    c.add_argument("--json", action="store_true", help="one JSON document on stdout")
    s = sub.add_parser("system", help="SSP 1.0 archive: controller + plant FMUs connected")
    s.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="shipped scenario name or .toml file (default: the default scenario)")
    s.add_argument("--run", default=None, metavar="LABEL",
                   help="the run to export (default: the first run)")
    s.add_argument("--out", default="pendulum.ssp", metavar="FILE",
                   help="the .ssp archive to write (default pendulum.ssp)")
    s.add_argument("--json", action="store_true", help="one JSON document on stdout")


def run(args: argparse.Namespace) -> int:
    """Write the artefact and print its path (or JSON)."""
    from ..jsonout import dumps

    if args.what == "controller":
        from ..export.controller import design_of, write_controller_fmu

        design = design_of(args.scenario, args.run, args.estimator)
        path = write_controller_fmu(design, args.out)
        doc = {"path": path, "scenario": design.record["scenario"],
               "run": design.record["run"], "parameters": design.parameters}
    else:
        from ..export.ssp import export_system

        path, doc = export_system(args.scenario, args.run, args.out)
    print(dumps(doc) if args.json else path)
    return 0
