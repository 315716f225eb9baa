"""A plant FMU is checked before ``pendhil export system`` packs it: an FMU named by
``$PENDHIL_FMU`` may be anything. It must be a ZIP whose ``modelDescription.xml`` is valid
against the official FMI schema (the XSDs fmpy ships), pass fmpy's model checks, offer
co-simulation and have every variable the system connects or sets.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Iterable
from pathlib import Path

from .output import ExportError


def check_fmu(path: str | os.PathLike[str], needed: Iterable[str], *,
              what: str = "the plant FMU") -> None:
    """Raise :class:`ExportError` naming ``what`` and the first problem of ``path``."""
    import fmpy
    from fmpy.validation import validate_fmu

    p = Path(path)
    if not zipfile.is_zipfile(p):
        raise ExportError(f"{what} {p} is not an FMU (not a ZIP archive); nothing written")
    try:
        md = fmpy.read_model_description(str(p), validate=True)
    except Exception as exc:  # fmpy raises plain Exception/KeyError/XMLSyntaxError
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ExportError(f"{what} {p} is not a valid FMU: {first}; nothing written") from None
    problems = validate_fmu(str(p))
    if problems:
        raise ExportError(f"{what} {p} fails fmpy's checks: {problems[0]}; nothing written")
    if md.coSimulation is None:
        raise ExportError(f"{what} {p} has no co-simulation interface; nothing written")
    names = {v.name for v in md.modelVariables}
    missing = [n for n in needed if n not in names]
    if missing:
        raise ExportError(f"{what} {p} lacks the variables {missing} that the system "
                          "connects or sets; nothing written")
