"""The start values of an FMU of ours, written twice and the same: as ``start`` attributes
in ``modelDescription.xml`` (FMI 2.0 or 3.0) and as ``resources/start_values.txt``, which
the binary applies when it is instantiated (``fmu/src/fmu_resources.h``: by value
reference, one ``R|I|B <vr> <value>  <name>`` per line). So the XML and the library agree
in every importer, whether or not it sets start values; a binary that cannot find the file
refuses to instantiate.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import NamedTuple

from .output import ExportError, write_entry

FILE = "resources/start_values.txt"
#: FMI 2.0 ScalarVariable child / FMI 3.0 variable element -> the file's type letter
_KIND = {"Real": "R", "Float64": "R", "Integer": "I", "Int32": "I", "Boolean": "B"}


class Variable(NamedTuple):
    """A variable of the XML: the element that carries its ``start``, type letter, vr."""

    element: ET.Element
    kind: str
    vr: int


def fmt(value: float | int | bool) -> str:
    """The text of a start value: ``%.17g`` for floats (parses back to the same double)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return f"{value:.17g}"


def variables(root: ET.Element) -> dict[str, Variable]:
    """Name -> :class:`Variable` of an FMI 2.0 or 3.0 modelDescription root."""
    out: dict[str, Variable] = {}
    if root.get("fmiVersion", "").startswith("2"):
        for sv in root.iter("ScalarVariable"):
            typed = next(iter(sv), None)
            if typed is not None and typed.tag in _KIND:
                out[sv.get("name", "")] = Variable(typed, _KIND[typed.tag],
                                                   int(sv.get("valueReference", "-1")))
    else:
        mv = root.find("ModelVariables")
        for el in [] if mv is None else list(mv):
            if el.tag in _KIND:
                out[el.get("name", "")] = Variable(el, _KIND[el.tag],
                                                   int(el.get("valueReference", "-1")))
    return out


def apply(xml: bytes, values: dict[str, float | int | bool],
          description: str | None = None) -> tuple[bytes, str]:
    """(the XML with these start values [and description], start_values.txt's text)."""
    root = ET.fromstring(xml)
    if description is not None:
        root.set("description", description)
    table = variables(root)
    missing = sorted(set(values) - set(table))
    if missing:
        raise ExportError(f"the FMU {root.get('modelName')!r} has no variables {missing}")
    lines = ["# start values of this export (the same as modelDescription.xml's); "
             "R|I|B <valueReference> <value> <name>"]
    for name, value in values.items():
        var = table[name]
        if var.kind == "R":
            value = float(value)
        elif var.kind == "I":
            value = int(value)
        else:
            value = bool(value)
        var.element.set("start", fmt(value))
        lines.append(f"{var.kind} {var.vr} {fmt(value)} {name}")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True), "\n".join(lines) + "\n"


def is_ours(fmu: str | os.PathLike[str]) -> bool:
    """Whether ``fmu`` is built on pendhil's glue (it carries resources/start_values.txt)."""
    try:
        with zipfile.ZipFile(fmu) as z:
            return FILE in z.namelist()
    except (OSError, zipfile.BadZipFile):
        return False


def write_fmu(src: str | os.PathLike[str], dst: Path,
              values: dict[str, float | int | bool], *, description: str | None = None,
              extra: dict[str, bytes] | None = None) -> None:
    """Copy the FMU ``src`` to ``dst`` with ``values`` as its start values (XML and
    resources/start_values.txt) and the ``extra`` files added."""
    if not is_ours(src):
        raise ExportError(f"{src} has no {FILE}: built before pendhil's FMI glue kept its "
                          "start values there (run `pendhil fmu build`), or not on that glue; "
                          "its binary would not run the start values its XML declares")
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as z:
        xml = zin.read("modelDescription.xml")
        md, text = apply(xml, values, description)
        for item in zin.infolist():
            if item.filename in (FILE, *(extra or {})):
                continue
            data = md if item.filename == "modelDescription.xml" else zin.read(item.filename)
            z.writestr(item, data)
        write_entry(z, FILE, text)
        for name, data in (extra or {}).items():
            write_entry(z, name, data)


def read(fmu: str | os.PathLike[str]) -> str:
    """The text of an FMU's resources/start_values.txt (for reports and tests)."""
    with zipfile.ZipFile(Path(fmu)) as z:
        return z.read(FILE).decode()
