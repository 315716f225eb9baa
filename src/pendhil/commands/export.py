"""``pendhil export controller|system``: the controller as an FMU, the loop as an SSP.

Examples::

    pendhil export controller               # default scenario, first run: ./StatePIController.fmu
    pendhil export controller --scenario saturation --run tracking --out build/ --fmi 3
    pendhil export system --scenario default --out pendulum.ssp --force

``--out`` is a file, or a directory (an existing one, or a path ending in ``/``) for the
default file name; an existing file is replaced only with ``--force``.
"""

from __future__ import annotations

import argparse


def _common(p: argparse.ArgumentParser, default_out: str, out_help: str) -> None:
    p.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="shipped scenario name or .toml file (default: the default scenario)")
    p.add_argument("--run", default=None, metavar="LABEL",
                   help="the run to export (default: the first run)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of the FMU(s): 2 (default) or 3")
    p.add_argument("--out", default=default_out, metavar="DIR|FILE", help=out_help)
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-actions ``controller`` and ``system``."""
    sub = parser.add_subparsers(dest="what", metavar="WHAT", required=True)
    c = sub.add_parser("controller", help="StatePIController.fmu with a scenario's design")
    _common(c, ".", "output directory (for StatePIController.fmu) or .fmu path (default .)")
    c.add_argument("--estimator", choices=("kalman", "luenberger"), default=None,
                   help="put the observer inside the FMU (with the run's estimator settings): "
                   "its inputs x, theta, F are then the measurements y")
    s = sub.add_parser("system", help="SSP 1.0 archive: controller + plant FMUs connected")
    _common(s, "pendulum.ssp", "the .ssp archive to write, or a directory for pendulum.ssp "
            "(default pendulum.ssp)")
    s.add_argument("--estimator", choices=("run", "kalman", "luenberger", "none"),
                   default="run",
                   help="the observer inside the controller FMU: the run's own (default; "
                   "none if it has none), kalman, luenberger, or none (six states fed back)")
    s.add_argument("--system-connectors", action="store_true",
                   help="give the system connectors of its own (disturbance inputs, the "
                   "controller's fault/reset/track/u_applied, the plant's states and u as "
                   "outputs) so that it is a block of a bigger system; the disturbances then "
                   "come from outside. Valid SSP 1.0 and run by fmpy, refused by libcosim "
                   "0.0.6 and Ecos 0.7.2")


def run(args: argparse.Namespace) -> int:
    """Write the artefact and print its path (or JSON)."""
    from ..jsonout import dumps

    if args.what == "controller":
        from ..export.controller import design_of, write_controller_fmu

        design = design_of(args.scenario, args.run, args.estimator)
        path = write_controller_fmu(design, args.out, fmi=args.fmi, force=args.force)
        doc = {"path": path, "scenario": design.record["scenario"],
               "run": design.record["run"], "fmi": args.fmi, "parameters": design.parameters}
    else:
        from ..export.ssp import export_system

        path, doc = export_system(args.scenario, args.run, args.out, estimator=args.estimator,
                                  fmi=args.fmi, force=args.force,
                                  system_connectors=args.system_connectors)
    print(dumps(doc) if args.json else path)
    return 0
