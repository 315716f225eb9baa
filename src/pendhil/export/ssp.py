"""``pendhil export system``: the closed loop of one scenario run as an SSP 1.0 archive.

The archive holds ``SystemStructure.ssd`` (two components, connected: the plant's six
state outputs to the controller's inputs of the same names, the controller's ``u`` to
the plant's ``u``), both FMUs under ``resources/`` and their parameter values as SSV files
(``resources/plant.ssv``: the run's PendulumParams and initial state x0 as the plant's
``x_start`` … ``F_dot_start`` parameters;
``resources/controller.ssv``: the designed block's values, the same as the exported FMU's
start values). A fixed-step annotation for OSP/libcosim gives the base step Ts.

What the system does *not* hold: the scenario's disturbance pulses, sensor models and
estimator (the controller feeds back the plant's true state), so it is the ideal-sensor
loop of the run.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from ..plant import FRICTION_MODELS, TD_COUPLINGS, PendulumParams
from .controller import _fmt, design_of, scenario_run, write_controller_fmu

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
STATES = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")
_UNITS = dict(zip(STATES, ("m", "m/s", "rad", "rad/s", "N", "N/s"), strict=True))
_ENUMS = {"friction": FRICTION_MODELS, "td_coupling": TD_COUPLINGS}

for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP)):
    ET.register_namespace(_prefix, _uri)


def plant_parameters(params: PendulumParams,
                     x0: tuple[float, ...]) -> dict[str, float | int | bool]:
    """The plant FMU's parameter and start values for ``params`` and initial state x0."""
    values: dict[str, float | int | bool] = {}
    for name, value in params.as_dict().items():
        if name in _ENUMS:
            values[name] = _ENUMS[name].index(str(value))
        else:
            values[name] = float(value)
    # the *_start parameters, not the states' start values: an SSP master (libcosim) may
    # apply parameter sets to parameters and inputs only
    values.update({f"{name}_start": float(v) for name, v in zip(STATES, x0, strict=True)})
    return values


#: the name of both parameter sets: Ecos applies a named set to every component at
#: initialisation (``EcosSimulation.init(parameter_set=PARAMETER_SET)``), libcosim applies
#: every bound set
PARAMETER_SET = "initialValues"


def ssv(values: dict[str, float | int | bool], name: str = PARAMETER_SET) -> bytes:
    """An SSP 1.0 parameter set (SSV) document of these values."""
    root = ET.Element(f"{{{SSV}}}ParameterSet", version="1.0", name=name)
    params = ET.SubElement(root, f"{{{SSV}}}Parameters")
    for key, value in values.items():
        p = ET.SubElement(params, f"{{{SSV}}}Parameter", name=key)
        kind = ("Boolean" if isinstance(value, bool) else
                "Integer" if isinstance(value, int) else "Real")
        ET.SubElement(p, f"{{{SSV}}}{kind}", value=_fmt(value))
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _component(elements: ET.Element, name: str, source: str,
               connectors: list[tuple[str, str, str]], ssv_file: str) -> None:
    c = ET.SubElement(elements, f"{{{SSD}}}Component", name=name,
                      type="application/x-fmu-sharedlibrary", source=source)
    conns = ET.SubElement(c, f"{{{SSD}}}Connectors")
    for cname, kind, unit in connectors:
        conn = ET.SubElement(conns, f"{{{SSD}}}Connector", name=cname, kind=kind)
        ET.SubElement(conn, f"{{{SSC}}}Real", unit=unit)
    bindings = ET.SubElement(c, f"{{{SSD}}}ParameterBindings")
    ET.SubElement(bindings, f"{{{SSD}}}ParameterBinding", source=ssv_file)


def system_structure(name: str, ts: float, stop_time: float) -> bytes:
    """SystemStructure.ssd of the loop (see the module docstring)."""
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", version="1.0", name=name,
                      generationTool="pendhil export system")
    system = ET.SubElement(root, f"{{{SSD}}}System", name=name)
    elements = ET.SubElement(system, f"{{{SSD}}}Elements")
    _component(elements, "plant", "resources/PneumaticPendulum.fmu",
               [("u", "input", "V")] + [(s, "output", _UNITS[s]) for s in STATES],
               "resources/plant.ssv")
    _component(elements, "controller", "resources/StatePIController.fmu",
               [(s, "input", _UNITS[s]) for s in STATES] + [("u", "output", "V")],
               "resources/controller.ssv")
    connections = ET.SubElement(system, f"{{{SSD}}}Connections")
    for s in STATES:
        ET.SubElement(connections, f"{{{SSD}}}Connection", startElement="plant",
                      startConnector=s, endElement="controller", endConnector=s)
    ET.SubElement(connections, f"{{{SSD}}}Connection", startElement="controller",
                  startConnector="u", endElement="plant", endConnector="u")
    units = ET.SubElement(root, f"{{{SSD}}}Units")
    for unit, base in (("m", {"m": "1"}), ("m/s", {"m": "1", "s": "-1"}),
                       ("rad", {"rad": "1"}), ("rad/s", {"rad": "1", "s": "-1"}),
                       ("N", {"kg": "1", "m": "1", "s": "-2"}),
                       ("N/s", {"kg": "1", "m": "1", "s": "-3"}),
                       ("V", {"kg": "1", "m": "2", "s": "-3", "A": "-1"})):
        u = ET.SubElement(units, f"{{{SSC}}}Unit", name=unit)
        ET.SubElement(u, f"{{{SSC}}}BaseUnit", base)
    exp = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime="0",
                        stopTime=_fmt(stop_time))
    ann = ET.SubElement(ET.SubElement(exp, f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation",
                        type="com.opensimulationplatform")
    algo = ET.SubElement(ann, f"{{{OSP}}}Algorithm")
    ET.SubElement(algo, f"{{{OSP}}}FixedStepAlgorithm", baseStepSize=_fmt(ts))
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_system(scenario_name: str | None, run_label: str | None,
                  out: str | os.PathLike[str]) -> tuple[Path, dict[str, Any]]:
    """Write the SSP archive of one run (default: the first) to ``out``; returns its path
    and a summary (scenario, run, Ts, stop time, what is left out)."""
    from ..fmu import fmu_path

    scenario, run = scenario_run(scenario_name, run_label)
    design = design_of(scenario_name, run.label)
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pendhil-ssp-") as tmp:
        ctl = write_controller_fmu(design, Path(tmp) / "StatePIController.fmu")
        fd, part = tempfile.mkstemp(prefix=".export-", suffix=".ssp", dir=target.parent)
        os.close(fd)
        try:
            with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("SystemStructure.ssd",
                           system_structure(scenario.name, scenario.ts, scenario.duration))
                z.write(ctl, "resources/StatePIController.fmu")
                z.write(fmu_path(), "resources/PneumaticPendulum.fmu")
                z.writestr("resources/plant.ssv",
                           ssv(plant_parameters(run.plant, run.x0)))
                z.writestr("resources/controller.ssv", ssv(design.parameters))
            shutil.move(part, target)
        finally:
            if os.path.exists(part):
                os.unlink(part)
    left_out = [k for k, present in (("disturbances", bool(run.disturbances)),
                                     ("estimator", run.estimator.type != "none")) if present]
    return target, {"path": target, "scenario": scenario.name, "run": run.label,
                    "ts": scenario.ts, "stop_time": scenario.duration,
                    "not_included": left_out + ["sensor model"]}
