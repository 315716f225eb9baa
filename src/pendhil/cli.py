"""The ``pendhil`` command line: one entry point, one module per sub-command."""

from __future__ import annotations

import argparse
import importlib
import logging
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
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more messages on stderr (-v: info, -vv: debug; default: "
                             "warnings and errors)")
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


class _StderrHandler(logging.Handler):
    """Writes each record to whatever ``sys.stderr`` is at that time (a redirected stderr
    gets the messages too)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
        except Exception:  # noqa: BLE001 - logging must not raise
            self.handleError(record)


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"pendhil: {record.levelname.lower()}: {record.getMessage()}" + (
            "\n" + self.formatException(record.exc_info) if record.exc_info else "")


def _configure_logging(verbosity: int) -> None:
    """What the library's loggers (``pendhil.*``, ``logging.getLogger(__name__)``) put on
    stderr: warnings and errors, ``-v`` info, ``-vv`` debug. The library itself never
    configures logging (python-can's convention); this is the command line's choice."""
    log = logging.getLogger("pendhil")
    if not any(isinstance(h, _StderrHandler) for h in log.handlers):
        handler = _StderrHandler()
        handler.setFormatter(_Formatter())
        log.addHandler(handler)
    log.setLevel(logging.DEBUG if verbosity > 1 else
                 logging.INFO if verbosity == 1 else logging.WARNING)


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
    _configure_logging(args.verbose)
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
