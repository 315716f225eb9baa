"""Validation of every archive pendhil writes against the official schemas that fmpy ships:
SSP 1.0 (fmpy/ssp/schema: SystemStructureDescription.xsd, …ParameterValues.xsd), FMI 2.0
and 3.0 modelDescription (fmpy/schema/fmi2, fmi3) and the FMI 3.0 buildDescription
(fmi3BuildDescription.xsd), each through lxml, plus fmpy's own readers and model checks.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import fmpy
from fmpy.validation import validate_fmu
from lxml import etree

SCHEMAS = Path(fmpy.__file__).parent / "schema"
SSP_SCHEMAS = Path(fmpy.__file__).parent / "ssp" / "schema"
_cache: dict[Path, etree.XMLSchema] = {}


def _schema(path: Path) -> etree.XMLSchema:
    if path not in _cache:
        _cache[path] = etree.XMLSchema(etree.parse(str(path)))
    return _cache[path]


def assert_valid(xml: bytes, xsd: Path, what: str) -> None:
    """``xml`` is valid against ``xsd`` (the schema's own messages otherwise)."""
    schema = _schema(xsd)
    doc = etree.parse(io.BytesIO(xml))
    assert schema.validate(doc), f"{what} against {xsd.name}: " + "; ".join(
        f"line {e.line}: {e.message}" for e in schema.error_log)


def assert_fmu_valid(data: bytes | str | Path, what: str = "FMU") -> str:
    """An FMU (bytes or path): its modelDescription.xml against the FMI 2.0 or 3.0 XSD and
    an FMI 3.0 buildDescription.xml against its XSD; returns the FMI version."""
    raw = data if isinstance(data, bytes) else Path(data).read_bytes()
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        md = z.read("modelDescription.xml")
        names = z.namelist()
        build = z.read("sources/buildDescription.xml") \
            if "sources/buildDescription.xml" in names else None
    version = etree.fromstring(md).get("fmiVersion", "")
    if version.startswith("2"):
        assert_valid(md, SCHEMAS / "fmi2" / "fmi2ModelDescription.xsd", what)
    else:
        assert version == "3.0", f"{what}: fmiVersion {version!r}"
        assert_valid(md, SCHEMAS / "fmi3" / "fmi3ModelDescription.xsd", what)
        assert build is not None, f"{what}: FMI 3.0 source FMU without buildDescription.xml"
        assert_valid(build, SCHEMAS / "fmi3" / "fmi3BuildDescription.xsd", what)
    return version


def assert_fmu_file_valid(path: str | Path, what: str = "FMU") -> str:
    """:func:`assert_fmu_valid` on a file, plus fmpy's reader (validate=True) and checks."""
    version = assert_fmu_valid(Path(path), what)
    fmpy.read_model_description(str(path), validate=True)
    assert validate_fmu(str(path)) == [], what
    return version


def assert_ssp_valid(path: str | Path, tmp_dir: Path) -> list[str]:
    """The SSP archive: its .ssd and every .ssv and .ssb against the SSP 1.0 XSDs, fmpy's reader
    with validate=True, and every FMU inside like :func:`assert_fmu_file_valid`; returns
    the FMI versions of the FMUs inside."""
    from fmpy.ssp.ssd import read_ssd

    versions = []
    with zipfile.ZipFile(path) as z:
        assert_valid(z.read("SystemStructure.ssd"),
                     SSP_SCHEMAS / "SystemStructureDescription.xsd", "SystemStructure.ssd")
        for name in z.namelist():
            if name.endswith(".ssv"):
                assert_valid(z.read(name), SSP_SCHEMAS / "SystemStructureParameterValues.xsd",
                             name)
            elif name.endswith(".ssb"):
                assert_valid(z.read(name), SSP_SCHEMAS / "SystemStructureSignalDictionary.xsd",
                             name)
            elif name.endswith(".fmu"):
                inner = tmp_dir / Path(name).name
                inner.write_bytes(z.read(name))
                versions.append(assert_fmu_file_valid(inner, name))
    read_ssd(str(path), validate=True)
    return versions
