"""The text of session events (``/events``, ``foxglove.Log``): numbers for people, source
names.

``for_people("safe state since 1.5030000000000001 s")`` → ``"safe state since 1.503 s"``:
a decimal number written with 7 or more fractional digits (float noise, or more digits
than anybody reads) is rewritten with 6 significant digits (``%.6g``); integers, short
decimals and hexadecimal stay as written.
"""

from __future__ import annotations

import re
from pathlib import Path

_LONG_NUMBER = re.compile(r"(?<![\w.])[-+]?\d+\.\d{7,}(?:[eE][-+]?\d+)?(?![\w.])")
_PACKAGE_ROOT = Path(__file__).resolve().parents[3]  # src/


def _short(m: re.Match[str]) -> str:
    return f"{float(m.group(0)):.6g}"


def for_people(message: str) -> str:
    """``message`` with every long decimal number rounded to 6 significant digits."""
    return _LONG_NUMBER.sub(_short, message)


def source_name(filename: str) -> str:
    """A source file as an event's ``file``: relative to the directory holding the
    ``pendhil`` package (``pendhil/hil/runner.py``), else as given."""
    try:
        return Path(filename).resolve().relative_to(_PACKAGE_ROOT).as_posix()
    except ValueError:
        return filename
