"""Write a model's FMI 3.0 modelDescription.xml and buildDescription.xml from its FMI 2.0
modelDescription.xml: the same variables, value references, start values and units.

    python fmu/fmi3/description.py fmu/PneumaticPendulum   # -> modelDescription3.xml,
                                                          #    buildDescription.xml

The FMI 3.0 glue (src/fmi3.c) adds two kinds of variables that FMI 3.0 asks for and
FMI 2.0 does not have: the independent variable ``time`` (value reference TIME_VR) and,
for model exchange, one variable per event indicator (INDICATOR_VR + i). Needs only the
Python standard library; tests/fmu/test_fmi3.py checks the written files are up to date.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

TIME_VR = 1000000  # src/fmi3.c: FMI3_TIME_VR
INDICATOR_VR = 1000001  # src/fmi3.c: FMI3_INDICATOR_VR (+ i)
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
GLUE = ("fmi3.c", "fmi3_modes.c", "fmi3_values.c")  # src/: every .c of the FMI 3.0 glue


def _indent(elem: ET.Element, level: int = 0) -> None:
    pad = "\n" + "  " * level
    if len(elem):
        elem.text = pad + "  "
        for child in elem:
            _indent(child, level + 1)
        child.tail = pad
    if level and not elem.tail:
        elem.tail = pad


def _reinit_names(md2: ET.Element) -> set[str]:
    """The states the FMU resets at events (FMI 3.0 ``reinit="true"``), named in the FMI 2.0
    file as ``<VendorAnnotations><Tool name="pendhil"><fmi3 reinit="x x_dot …"/>``."""
    el = md2.find("VendorAnnotations/Tool[@name='pendhil']/fmi3")
    return set(el.get("reinit", "").split()) if el is not None else set()


def convert(md2: ET.Element) -> tuple[ET.Element, ET.Element]:
    """(FMI 3.0 modelDescription, buildDescription) for an FMI 2.0 modelDescription."""
    svs = md2.find("ModelVariables")
    assert svs is not None
    variables = list(svs.iter("ScalarVariable"))
    vr_of_index = {i + 1: sv.get("valueReference") for i, sv in enumerate(variables)}
    me, cs = md2.find("ModelExchange"), md2.find("CoSimulation")
    n_z = int(md2.get("numberOfEventIndicators", "0"))
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": md2.get("modelName", ""),
        "instantiationToken": md2.get("guid", ""),
        "description": md2.get("description", ""),
        "generationTool": md2.get("generationTool", ""), "version": md2.get("version", ""),
        "variableNamingConvention": md2.get("variableNamingConvention", "flat")})
    ident = (me if me is not None else cs).get("modelIdentifier", "")  # type: ignore[union-attr]
    if me is not None:
        ET.SubElement(root, "ModelExchange", {
            "modelIdentifier": ident, "canGetAndSetFMUState": "true",
            "canSerializeFMUState": "true", "needsCompletedIntegratorStep": "false"})
    if cs is not None:
        ET.SubElement(root, "CoSimulation", {
            "modelIdentifier": ident,
            "canHandleVariableCommunicationStepSize":
                cs.get("canHandleVariableCommunicationStepSize", "false"),
            "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
            "hasEventMode": "false"})
    for tag in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        el = md2.find(tag)
        if el is not None:
            root.append(el)
    mv = ET.SubElement(root, "ModelVariables")
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(TIME_VR),
                                  "causality": "independent", "variability": "continuous",
                                  "unit": "s", "description": "simulation time"})
    reinit = _reinit_names(md2)
    for sv in variables:
        typed = next(iter(sv))
        attrs = {k: v for k, v in sv.attrib.items()}
        for k, v in typed.attrib.items():
            attrs[k] = vr_of_index[int(v)] if k == "derivative" else v  # type: ignore[assignment]
        if sv.get("name") in reinit:
            attrs["reinit"] = "true"
        ET.SubElement(mv, TYPES[typed.tag], attrs)
    for i in range(n_z):
        ET.SubElement(mv, "Float64", {
            "name": f"event_indicator[{i + 1}]", "valueReference": str(INDICATOR_VR + i),
            "causality": "local", "variability": "continuous", "initial": "calculated",
            "description": f"event indicator {i + 1} (> 0 while the current modes hold)"})
    ms = ET.SubElement(root, "ModelStructure")
    ms2 = md2.find("ModelStructure")
    assert ms2 is not None

    def unknowns(section: str, tag: str) -> None:
        sec = ms2.find(section)  # type: ignore[union-attr]
        for u in ([] if sec is None else sec.iter("Unknown")):
            attrs = {"valueReference": str(vr_of_index[int(u.get("index", "0"))])}
            deps = u.get("dependencies")
            if deps is not None:
                attrs["dependencies"] = " ".join(str(vr_of_index[int(d)]) for d in deps.split())
            ET.SubElement(ms, tag, attrs)

    unknowns("Outputs", "Output")
    unknowns("Derivatives", "ContinuousStateDerivative")
    unknowns("InitialUnknowns", "InitialUnknown")
    for i in range(n_z):
        ET.SubElement(ms, "EventIndicator", {"valueReference": str(INDICATOR_VR + i)})
    src = (me if me is not None else cs).find("SourceFiles")  # type: ignore[union-attr]
    files = [f.get("name", "") for f in ([] if src is None else src.iter("File"))]
    files = [f for f in files if not f.startswith("fmi2")] + list(GLUE)
    build = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    conf = ET.SubElement(build, "BuildConfiguration", {"modelIdentifier": ident})
    fs = ET.SubElement(conf, "SourceFileSet", {
        "language": "C99", "compilerOptions": "-ffp-contract=off"})
    for f in files:
        ET.SubElement(fs, "SourceFile", {"name": f})
    _indent(root)
    _indent(build)
    return root, build


def write(model_dir: Path) -> tuple[Path, Path]:
    """Write ``modelDescription3.xml`` and ``buildDescription.xml`` into model_dir."""
    md2 = ET.parse(model_dir / "modelDescription.xml").getroot()
    root, build = convert(md2)
    out = model_dir / "modelDescription3.xml", model_dir / "buildDescription.xml"
    note = ("<!-- generated from modelDescription.xml by fmu/fmi3/description.py: "
            "do not edit -->\n")
    for path, el in zip(out, (root, build), strict=True):
        text = ET.tostring(el, encoding="unicode")
        path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n' + note + text + "\n",
                        encoding="utf-8")
    return out


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        for p in write(Path(arg)):
            print(p)
