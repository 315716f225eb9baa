"""``python -m pendhil`` is the ``pendhil`` command."""

import sys

from .cli import main

sys.exit(main())
