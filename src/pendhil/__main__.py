"""``python -m pendhil`` is the ``pendhil`` command."""

import sys

from .cli import entry

sys.exit(entry())
