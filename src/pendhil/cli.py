# PYTHON_ARGCOMPLETE_OK
"""The ``pendhil`` command line: one entry point, one module per sub-command.

Shell completion (``pip install "pendhil[completion]"``, then once
``eval "$(register-python-argcomplete pendhil)"`` in the shell's rc file) completes
commands and the options of the command being typed.
"""

from __future__ import annotations

import argparse
import codecs
import gc
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from . import __version__
from .commands import COMMANDS
from .errors import PendhilError


class _VersionAction(argparse.Action):
    """``--version``: pendhil's version and, in a git checkout, the revision (``-dirty``
    for changed sources) — asked of git only when the option is used."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS,
                 default: str = argparse.SUPPRESS, help: str | None = None) -> None:
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        print(version_text())
        parser.exit()


def version_text() -> str:
    """``pendhil X.Y.Z`` plus `` (git REV)`` when the package runs from a git checkout."""
    from .log.record.metadata import git_revision

    rev = git_revision()
    if not rev:
        return f"pendhil {__version__}"
    dirty = "-dirty" if rev.endswith("-dirty") else ""
    return f"pendhil {__version__} (git {rev[:12]}{dirty})"


EXAMPLES = """examples:
  pendhil sim                                   # the default scenario on the plant FMU
  pendhil sim --scenario paper-fig6 --json      # a shipped scenario, one JSON document
  pendhil hil --lockstep --duration 2           # over CAN against the virtual rig
  pendhil design --method ackermann             # the paper's gains, u = -K x
  pendhil analyze logs/FILE.mcap --plot out.png # metrics and a figure of a session
  pendhil log list                              # the sessions in ./logs (or: log list DIR)
  pendhil log export logs/FILE.mcap --format parquet --topic session --out tables/
  pendhil sweep sweeps/robustness.toml --out results/
  pendhil COMMAND --help                        # a command's options and examples

-v/-q go before or after the command: pendhil -v sim, pendhil sim -vv.
"""


def _examples(doc: str | None) -> str | None:
    """The ``Examples::`` block of a command module's docstring, for its --help."""
    if not doc or "Examples::" not in doc:
        return None
    lines: list[str] = []
    for line in doc.split("Examples::", 1)[1].split("\n")[1:]:
        if line and not line.startswith(" "):
            break
        lines.append(line)
    text = "\n".join(lines).strip("\n")
    return "examples:\n" + text + "\n" if text else None


def _verbosity_flags(parser: argparse.ArgumentParser) -> None:
    """-v/-q on a command's parser (and its actions' parsers), so they may follow the
    command; they add to the ones before it (SUPPRESS: absent unless given)."""
    have = {o for a in parser._actions for o in a.option_strings}
    if "-v" not in have:
        parser.add_argument("-v", action="count", dest="sub_verbose",
                            default=argparse.SUPPRESS,
                            help="more messages on stderr (as before the command)")
    if "-q" not in have:
        parser.add_argument("-q", action="store_true", dest="sub_quiet",
                            default=argparse.SUPPRESS,
                            help="only errors on stderr (as before the command)")
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _verbosity_flags(sub)


def _build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pendhil",
        description="State-PI control of a pneumatic inverted pendulum: design, "
        "FMU co-simulation, CAN hardware-in-the-loop, MCAP session logs.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action=_VersionAction,
                        help="show the version (and git revision) and exit")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more messages on stderr (-v: info, -vv: debug; default: "
                             "warnings and errors)")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bars and only errors on stderr (progress bars "
                             "are drawn only on a terminal anyway)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        if name == wanted:  # import only the module of the command being run
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            p.epilog = _examples(module.__doc__)
            p.set_defaults(_run=module.run)
            _verbosity_flags(p)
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
    stderr: warnings and errors, ``-v`` info, ``-vv`` debug, ``-q`` (verbosity -1) errors.
    The library itself never configures logging (python-can's convention); this is the
    command line's choice."""
    log = logging.getLogger("pendhil")
    if not any(isinstance(h, _StderrHandler) for h in log.handlers):
        handler = _StderrHandler()
        handler.setFormatter(_Formatter())
        log.addHandler(handler)
    log.setLevel(logging.DEBUG if verbosity > 1 else logging.INFO if verbosity == 1 else
                 logging.ERROR if verbosity < 0 else logging.WARNING)


def _print_notes(exc: BaseException) -> None:
    """The notes a layer added on the way out (``BaseException.add_note``), one a line."""
    for note in getattr(exc, "__notes__", ()):
        print(note, file=sys.stderr)


def _autocomplete(parser: argparse.ArgumentParser) -> None:
    """Answer a shell's completion request (argcomplete; nothing when not installed or
    when the shell is not asking)."""
    if "_ARGCOMPLETE" not in os.environ:
        return
    try:
        import argcomplete
    except ImportError:
        return
    _attach_completers(parser)
    argcomplete.autocomplete(parser)


def _complete_sessions(prefix: str, **_kw: object) -> list[str]:
    """Session files (``*.mcap``, ``*.mcap.part``) and directories under ``prefix``."""
    import glob

    out = []
    for p in glob.glob(os.path.expanduser(prefix) + "*"):
        if os.path.isdir(p):
            out.append(p + "/")
        elif p.endswith((".mcap", ".mcap.part")):
            out.append(p)
    return out


def _complete_scenarios(prefix: str, **_kw: object) -> list[str]:
    """Shipped scenario names, and ``*.toml`` files and directories under ``prefix``."""
    import glob

    from .scenario.load import shipped_scenarios

    out = [n for n in shipped_scenarios() if n.startswith(prefix)]
    for p in glob.glob(os.path.expanduser(prefix) + "*"):
        if os.path.isdir(p):
            out.append(p + "/")
        elif p.endswith(".toml"):
            out.append(p)
    return out


def _complete_profiles(prefix: str, **_kw: object) -> list[str]:
    """Bus profile names (``drivers/profiles``) and python-can's own configuration."""
    from .can.profiles import PYTHON_CAN, available_profiles

    return [n for n in [*available_profiles(), PYTHON_CAN] if n.startswith(prefix)]


def _complete_faults(prefix: str, **_kw: object) -> list[str]:
    """Fault kinds, as the start of a ``KIND[:FRAME]@T…`` spec."""
    from .can.faults import KINDS

    return [k for k in KINDS if k.startswith(prefix)]


#: option string (or positional dest) → its completer
_COMPLETERS = {"--scenario": _complete_scenarios, "--profile": _complete_profiles,
               "--fault": _complete_faults, "--compare": _complete_sessions,
               "file": _complete_sessions}


def _attach_completers(parser: argparse.ArgumentParser) -> None:
    """argcomplete completers on the options that take profiles, scenarios, fault kinds
    and session files, in every (sub-)parser."""
    for action in parser._actions:
        keys = action.option_strings or [action.dest]
        for key in keys:
            fn = _COMPLETERS.get(key)
            if fn is not None:
                action.completer = fn  # type: ignore[attr-defined]
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _attach_completers(sub)


def _completion_words() -> list[str]:
    """The words of the command line being completed (so that the parser has the options
    of the command typed so far)."""
    return os.environ.get("COMP_LINE", "").split()[1:] if "_ARGCOMPLETE" in os.environ \
        else []


#: what the output uses beyond ASCII, spelled in ASCII for a stream that cannot encode it
_ASCII = {"θ": "theta", "Θ": "Theta", "ω": "omega", "Ω": "Omega", "ζ": "zeta", "µ": "u",
          "μ": "mu", "τ": "tau", "Δ": "Delta", "δ": "delta", "σ": "sigma", "π": "pi",
          "λ": "lambda", "ρ": "rho", "α": "alpha", "β": "beta", "φ": "phi", "κ": "kappa",
          "±": "+/-", "×": "x", "·": "*", "≈": "~", "≤": "<=", "≥": ">=", "≠": "!=",
          "−": "-", "–": "-", "—": "--", "…": "...", "→": "->", "←": "<-", "⇄": "<->",
          "²": "^2", "³": "^3", "°": "deg", "√": "sqrt", "∫": "int ", "‖": "||",
          "\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"', "\u1e8b": "x_dot",
          "\u0307": "_dot", "\u0302": "_hat"}  # combining dot / hat: θ̇ → theta_dot, x̂ → x_hat


def _ascii_fallback(exc: UnicodeError) -> tuple[str, int]:
    """Codec error handler ``pendhil-ascii``: the ASCII spelling of a known symbol
    (θ → theta, ± → +/-), else a backslash escape (``\\u2603``)."""
    if not isinstance(exc, UnicodeEncodeError):
        raise exc
    text = exc.object[exc.start:exc.end]
    return "".join(_ASCII.get(c) or c.encode("ascii", "backslashreplace").decode()
                   for c in text), exc.end


codecs.register_error("pendhil-ascii", _ascii_fallback)


def _ascii_safe_streams() -> None:
    """A stdout or stderr whose encoding cannot encode UTF-8 (``PYTHONIOENCODING=ascii``,
    a latin-1 terminal) gets the ``pendhil-ascii`` error handler: every message still
    prints, symbols in ASCII, never a UnicodeEncodeError."""
    for stream in (sys.stdout, sys.stderr):
        enc = (getattr(stream, "encoding", None) or "").lower().replace("_", "-")
        if enc.startswith("utf") or not hasattr(stream, "reconfigure"):
            continue
        try:
            stream.reconfigure(errors="pendhil-ascii")
        except (ValueError, OSError):  # pragma: no cover - a closed or odd stream
            pass


#: what BLAS threads cost a ``pendhil`` command that starts numpy: OpenBLAS starts one
#: thread per core at import and they spin after each call, ~0.1 s of CPU and 10-15 ms of
#: wall time per command on this project's 2-core machine (``pendhil sim --no-log
#: --no-plot``: 0.15 s wall / 0.24 s CPU against 0.14 s / 0.13 s), for matrices of at most
#: a dozen rows, which OpenBLAS never splits across threads anyway; sweep workers are one
#: per core already. A value the user set is kept.
BLAS_THREADS = {"OPENBLAS_NUM_THREADS": "1"}


def _single_threaded_blas() -> None:
    """:data:`BLAS_THREADS` as the environment's defaults, if numpy is not imported yet
    (then they could not take effect; and a program that imports pendhil.cli keeps its
    own)."""
    if "numpy" not in sys.modules:
        for k, v in BLAS_THREADS.items():
            os.environ.setdefault(k, v)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 failed check, 2 error)."""
    _single_threaded_blas()
    _ascii_safe_streams()
    args_list = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = _build_parser(args_list or _completion_words())
    _autocomplete(parser)
    args = parser.parse_args(args_list)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    quiet = args.quiet or getattr(args, "sub_quiet", False)
    verbosity = -1 if quiet else args.verbose + getattr(args, "sub_verbose", 0)
    _configure_logging(verbosity)
    log = logging.getLogger("pendhil.cli")
    log.debug("pendhil %s, Python %s, %s", __version__, sys.version.split()[0],
              sys.executable)
    log.debug("command %s: %s", args.command, {k: v for k, v in vars(args).items()
                                                if not k.startswith("_")})
    before = os.environ.get("TQDM_DISABLE")
    if quiet or not sys.stderr.isatty():  # tqdm reads TQDM_* as its defaults
        os.environ["TQDM_DISABLE"] = "1"
    try:
        return _run(args)
    finally:
        if before is None:
            os.environ.pop("TQDM_DISABLE", None)
        else:
            os.environ["TQDM_DISABLE"] = before


def entry() -> int:
    """The ``pendhil`` program (the console script, ``python -m pendhil``): :func:`main`,
    then ``gc.freeze()`` before the interpreter exits. The command's work is done by then
    (its files closed, its sessions finished; stdout, stderr and the logging handlers are
    flushed at exit as ever), and the interpreter's own garbage collections while it
    tears down — 11 ms of the 17 ms a `pendhil sim --no-log --no-plot` took to exit, 15
    of 22 ms for a recorded one — skip every object the command made. Objects are still
    freed as their references go; only a reference cycle's finalizer no longer runs at
    exit. :func:`main` itself (what tests and programs call) does not freeze."""
    try:
        return main()
    finally:
        gc.freeze()


def _run(args: argparse.Namespace) -> int:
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
