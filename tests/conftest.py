"""Shared by every test folder.

The folders under tests/ mirror the packages of src/pendhil (tests/can/ tests pendhil.can,
tests/hil/ pendhil.hil, …); the cross-cutting tests — the layers, the golden runs, the
command line, metrics and plots — stay here, beside the helpers every folder may use:
``nonlinear_reference.py`` (the numpy reference model of the plant), ``data/`` (inputs of
some tests) and ``golden/`` (the CLI's JSON of whole runs).
"""

from __future__ import annotations

import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent

# `import nonlinear_reference` from every folder (pytest puts only each test's own folder
# on sys.path)
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))
