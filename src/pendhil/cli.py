"""The ``pendhil`` command line: one entry point, one module per sub-command."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from . import __version__
from .commands import COMMANDS
from .errors import PendhilError


def _build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pendhil",
        description="State-PI control of a pneumatic inverted pendulum: design, "
        "FMU co-simulation, CAN hardware-in-the-loop, MCAP session logs.",
    )
    parser.add_argument("--version", action="version", version=f"pendhil {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == wanted:  # import only the module of the command being run
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            p.set_defaults(_run=module.run)
    return parser


#: options whose value may start with a minus sign (pole lists such as "-3+2j,-3-2j,…"),
#: which argparse would otherwise take for an option
_NEGATIVE_VALUE_OPTIONS = ("--poles",)


def _join_negative_values(args: list[str]) -> list[str]:
    """Rewrite ``--poles -3+2j,…`` as ``--poles=-3+2j,…`` so argparse accepts it."""
    out: list[str] = []
    i = 0
    while i < len(args):
        a = args[i]
        if a in _NEGATIVE_VALUE_OPTIONS and i + 1 < len(args) and args[i + 1].startswith("-") \
                and not args[i + 1].startswith("--"):
            out.append(f"{a}={args[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _print_notes(exc: BaseException) -> None:
    """The notes a layer added on the way out (``BaseException.add_note``), one a line."""
    for note in getattr(exc, "__notes__", ()):
        print(note, file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 failed check, 2 error)."""
    args_list = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = _build_parser(args_list)
    args = parser.parse_args(args_list)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except PendhilError as exc:
        print(f"pendhil: error: {exc}", file=sys.stderr)
        _print_notes(exc)
        return 2
    except KeyboardInterrupt as exc:
        print("pendhil: interrupted", file=sys.stderr)
        _print_notes(exc)  # e.g. where the session recorded so far was saved
        return 130
    except BrokenPipeError:
        # the reader of stdout went away (`pendhil … | head`): not an error of ours;
        # point stdout at /dev/null so the interpreter's final flush stays quiet
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
