"""Sub-commands of the ``pendhil`` command line, one module each.

Each module defines ``add_arguments(parser)`` and
``run(args) -> int`` (the exit status). :mod:`pendhil.cli` imports a module only when its
command is used, so a slow import (matplotlib, fmpy) costs only the commands that need it.
"""

#: command name -> (module, one-line help). The order is the order of ``pendhil --help``.
COMMANDS: dict[str, tuple[str, str]] = {
    "sim": ("pendhil.commands.sim", "closed-loop co-simulation with the plant FMU"),
    "design": ("pendhil.commands.design", "state-PI (Theorem 1) and Ackermann gains"),
    "paper": ("pendhil.commands.paper", "recompute every number and figure of the paper"),
    "fmu": ("pendhil.commands.fmu", "the plant FMU: path, build, clean"),
    "export": ("pendhil.commands.export", "the controller as an FMU, the loop as an SSP"),
    "hil": ("pendhil.commands.hil", "the controller over CAN against a (virtual) rig"),
    "rig": ("pendhil.commands.rig", "the virtual rig node in its own process (plant FMU)"),
    "analyze": ("pendhil.commands.analyze", "metrics, comparison and plots of sessions"),
    "log": ("pendhil.commands.log", "session logs: list, info, recover, export"),
    "sweep": ("pendhil.commands.sweep", "robustness sweeps: many varied runs, a table, a figure"),
}
