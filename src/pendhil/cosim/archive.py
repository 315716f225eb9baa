"""An FMU is a ZIP archive: its entry names are checked before anything is extracted.

An entry that is absolute (``/etc/x``), has a drive or device (``C:x``), a backslash
(``binaries\\linux64\\x.so``: a Windows separator, or a name that means something else
on another system) or a ``..`` component would be written outside the directory it is
extracted into, or under a name that differs between platforms; such an FMU is refused,
naming the entry, before fmpy reads or extracts anything (fmpy's own check raises a bare
``Exception``).
"""

from __future__ import annotations

import zipfile
from pathlib import Path, PurePosixPath

from ..fmu import FmuError


def unsafe_entry(name: str) -> str | None:
    """Why archive entry ``name`` is refused, or None when it stays inside the target."""
    if "\\" in name:
        return "has a backslash (FMU entries use forward slashes)"
    if name.startswith("/"):
        return "is absolute"
    if ":" in name:
        return "has a drive or device letter (':')"
    if ".." in PurePosixPath(name).parts:
        return "has a '..' component (it would be extracted outside the FMU's directory)"
    return None


def check_archive(path: Path) -> None:
    """:class:`FmuError` naming ``path`` and the first unsafe entry (or that it is not a
    ZIP archive at all)."""
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise FmuError(f"{path} is not an FMU (not a readable ZIP archive: {exc})") from None
    for name in names:
        why = unsafe_entry(name)
        if why is not None:
            raise FmuError(f"{path}: archive entry {name!r} {why}; nothing extracted")
