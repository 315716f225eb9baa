"""What the start-up benchmarks (cli_wall.py, import_time.py) share: how to start the
``pendhil`` command of a given source tree in a fresh interpreter."""

from __future__ import annotations

#: ``python -c`` source that runs ``pendhil`` from the source tree ``src`` (formatted in),
#: with any editable install's import hook taken out, and checks it imported that tree
LAUNCH = """
import sys
sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()
                    and 'skbc' not in repr(f).lower()]
sys.path.insert(0, {src!r})
from pendhil.cli import main
import pendhil
assert pendhil.__file__.startswith({src!r}), pendhil.__file__
sys.exit(main(sys.argv[1:]))
"""
