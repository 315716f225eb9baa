"""File names made from user text, never the name of an existing file.

One rule for sessions (``pendhil.log``) and figures (``pendhil sim``): :func:`slug` keeps
letters, digits, ``_``, ``.`` and ``-``; :func:`numbered` gives ``stem``, ``stem-1``,
``stem-2`` … to try in turn.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def slug(text: str, fallback: str = "session", max_len: int = 80) -> str:
    """``text`` as a file-name part: every run of other characters becomes one ``_``,
    leading and trailing ``.``/``_`` are dropped, at most ``max_len`` characters;
    ``fallback`` when nothing is left."""
    return (_UNSAFE.sub("_", text).strip("._") or fallback)[:max_len]


def numbered(stem: str) -> Iterator[str]:
    """``stem``, then ``stem-1``, ``stem-2`` … (endless: the caller stops at a free one)."""
    yield stem
    n = 0
    while True:
        n += 1
        yield f"{stem}-{n}"


def free_path(folder: Path, stem: str, suffix: str) -> Path:
    """``folder / (name + suffix)`` for the first name of :func:`numbered` that does not
    exist yet (not atomic: for exclusive creation, try ``os.open`` with ``O_EXCL`` on
    each name instead)."""
    for name in numbered(stem):
        path = folder / f"{name}{suffix}"
        if not path.exists():
            return path
    raise AssertionError("unreachable")  # numbered() never ends
