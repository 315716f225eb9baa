"""The exception every pendhil error derives from.

The command line prints a ``PendhilError`` as ``pendhil: error: <message>`` and exits
with status 2; anything else is a bug and keeps its traceback.
"""


class PendhilError(Exception):
    """Base class of pendhil's own, expected errors (bad input, missing files …)."""
