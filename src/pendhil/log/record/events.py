"""The text of session events (``/events``, ``foxglove.Log``): numbers for people, source
names.

``for_people("safe state since 1.5030000000000001 s")`` → ``"safe state since 1.503 s"``:
a decimal number written with 7 or more fractional digits (float noise, or more digits
than anybody reads) is rewritten with 6 significant digits (``%.6g``); integers, short
decimals and hexadecimal stay as written.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path


@cache
def _long_number() -> re.Pattern[str]:
    # compiled at the first event, not at the recorder's import (~0.2 ms)
    return re.compile(r"(?<![\w.])[-+]?\d+\.\d{7,}(?:[eE][-+]?\d+)?(?![\w.])")


@cache
def _package_root() -> Path:
    return Path(__file__).resolve().parents[3]  # src/


def _short(m: re.Match[str]) -> str:
    return f"{float(m.group(0)):.6g}"


def _has_long_fraction(message: str) -> bool:
    """True if some '.' in ``message`` is followed by 7 or more digits (what the pattern
    needs: most events have none, and then the pattern is never compiled)."""
    i = message.find(".")
    while i >= 0:
        j = i + 1
        while j < len(message) and message[j].isdigit():
            j += 1
        if j - i > 7:
            return True
        i = message.find(".", j)
    return False


def for_people(message: str) -> str:
    """``message`` with every long decimal number rounded to 6 significant digits."""
    return _long_number().sub(_short, message) if _has_long_fraction(message) else message


def source_name(filename: str) -> str:
    """A source file as an event's ``file``: relative to the directory holding the
    ``pendhil`` package (``pendhil/hil/runner.py``), else as given."""
    try:
        return Path(filename).resolve().relative_to(_package_root()).as_posix()
    except ValueError:
        return filename
