"""``pendhil fmu path|build|clean``: where the plant FMU is, rebuild it from source."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Sub-actions ``path`` (default), ``build`` and ``clean``."""
    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    p = sub.add_parser("path", help="print the path of the FMU in use (see pendhil.fmu)")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")
    p.add_argument("--no-build", action="store_true",
                   help="fail instead of building the FMU when none is found")
    p.add_argument("--fmi", choices=("2", "3"), default="2",
                   help="FMI version: 2 (default, the FMU pendhil sim uses) or 3 (its FMI 3.0 "
                   "twin from the same model.c: co-simulation and model exchange)")
    p.add_argument("--controller", action="store_true",
                   help="the controller FMU template (StatePIController.fmu) instead of the plant")
    b = sub.add_parser("build", help="rebuild the FMU from its C sources with CMake")
    b.add_argument("--out", metavar="DIR", default=None,
                   help="output directory (default: the cache that `fmu path` uses)")
    b.add_argument("--debug", action="store_true", help="CMAKE_BUILD_TYPE=Debug")
    b.add_argument("--bench", action="store_true", help="also build the C driver fmu_bench")
    b.add_argument("--verbose", action="store_true", help="show CMake's output on stderr")
    b.add_argument("--json", action="store_true", help="one JSON document on stdout")
    c = sub.add_parser("clean", help="remove the FMU built by `fmu build` (use the installed one)")
    c.add_argument("--json", action="store_true", help="one JSON document on stdout")


def run(args: argparse.Namespace) -> int:
    """Print a path (or JSON); FMU errors become :class:`pendhil.fmu.FmuError`."""
    from .. import fmu
    from ..jsonout import dumps

    action = args.action or "path"
    as_json = bool(getattr(args, "json", False))
    if action == "path":
        build_missing = not getattr(args, "no_build", False)
        name = fmu.CONTROLLER_FMU_NAME if getattr(args, "controller", False) else fmu.FMU_NAME
        if getattr(args, "fmi", "2") == "3":
            path, how = fmu.fmi3_path(name, build_if_missing=build_missing)
        elif name == fmu.CONTROLLER_FMU_NAME:
            path, how = fmu.controller_template(build_if_missing=build_missing), "template"
        else:
            path, how = fmu.locate(build_if_missing=build_missing)
        print(dumps({"path": path, "found_by": how}) if as_json else path)
        return 0
    if action == "build":
        path = fmu.build(args.out, build_type="Debug" if args.debug else "Release",
                         bench=args.bench, verbose=args.verbose)
        in_use, how = fmu.locate(build_if_missing=False)
        if as_json:
            print(dumps({"path": path, "in_use": in_use, "found_by": how}))
        else:
            print(path)
        return 0
    removed = fmu.clean()
    print(dumps({"removed": removed}) if as_json else "\n".join(str(p) for p in removed))
    return 0
