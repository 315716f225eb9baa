"""``pendhil export system``: the closed loop of one scenario run as an SSP 1.0 archive.

The archive holds ``SystemStructure.ssd`` (plant and controller, connected: the plant's
state outputs to the controller's inputs of the same names — all six, or with the
estimator inside the controller the measured three, x, theta and the acting force F_a
(into its input F), plus p_A and p_B with the wire's quantiser, as pendhil's loop measures
them — and the controller's ``u`` to the plant's ``u``), the FMUs under ``resources/``
(FMI 2.0, or with ``fmi=3`` their FMI 3.0 twins), their parameter values as SSV files
(``resources/plant.ssv``: the run's PendulumParams and initial state x0 as the plant's
``x_start`` … ``F_dot_start`` parameters; ``resources/controller.ssv``: the designed
block's values) and a signal dictionary of the loop's signals (``resources/signals.ssb``).
The same values are the start values of every FMU in the archive (their XML and their
``resources/start_values.txt``, :mod:`.start_values`), so a master that ignores parameter
bindings (fmpy's ``simulate_ssp``) runs the same loop. A fixed-step annotation for
OSP/libcosim in ``DefaultExperiment`` gives the base step Ts. With ``system_connectors``
the system has connectors of its own (:data:`SYSTEM_INPUTS`, :data:`SYSTEM_OUTPUTS`).

A run with disturbance pulses gets a third component, ``disturbance``
(``resources/DisturbanceSchedule.fmu``, :func:`disturbance_table`): the run's schedule as
piecewise-constant outputs ``F_dist``, ``tau_dist`` connected to the plant's inputs of
the same names, sampled at k·Ts as pendhil's loop samples it. Its outputs at t_k are the
schedule's value at t_k, so a Jacobi master hands the plant the same disturbance over
[t_k, t_k+1] as pendhil's loop (no extra delay: the schedule depends on time only).

With the estimator inside, the run's sensor model is inside the controller FMU too
(:func:`sensor_parameters`, the FMU's ``sensors`` parameter): the wire's quantiser
(``pendhil.cosim.rig.WireSensors``: x and θ to encoder counts, F = A_p (p_A − p_B) from
two pressure counts, the plant's ``p_A``, ``p_B`` connected to the controller's inputs of
the same names) or a noiseless step quantiser on x, θ, F_a. A separate sensor FMU between
plant and controller would add one period of delay in a Jacobi master; inside the
controller it measures the same y at t_k that pendhil's loop measures.

What the system does *not* hold, and why (also in the summary's ``not_included``): sensor
noise (pendhil draws it from numpy's generator stream, ``default_rng(seed)``; a C FMU
would have to reimplement numpy's PCG64 and its Gaussian sampler to reproduce a run's
numbers, and a different stream would be a different run) — such a run is exported
without noise, said so; and without the estimator, the sensor model (the six states are
fed back exactly, as pendhil's full-state loop does).
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..plant import ENUM_PARAMETERS, PendulumParams
from . import start_values
from .check import check_fmu
from .controller import ControllerDesign, design_of, scenario_run, write_controller_fmu
from .output import ExportError, atomic_output, output_path, write_entry
from .ssb import (
    BASE_UNITS,
    DISTURBANCES,
    SIGNALS_FILE,
    SSB,
    SSC,
    STATES,
    UNITS,
    loop_signals,
    signal_dictionary,
    unit_definitions,
    xml_bytes,
)

if TYPE_CHECKING:
    from ..scenario import RunSpec, Scenario

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: (plant output, controller input) with the estimator inside: the measurements y =
#: [x, θ, F_a], the force that acts on the slider (what pendhil's FmuRig measures,
#: A_p (p_A − p_B)), into the controller's inputs x, theta, F
MEASURED = (("x", "x"), ("theta", "theta"), ("F_a", "F"))
#: without it: the six states of the plant into the inputs of the same names
FULL_STATE = tuple((s, s) for s in STATES)
SSP_FILE = "pendulum.ssp"
_ENUMS = ENUM_PARAMETERS

for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("ssb", SSB), ("osp", OSP)):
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


def plant_start_values(params: PendulumParams,
                       x0: tuple[float, ...]) -> dict[str, float | int | bool]:
    """:func:`plant_parameters` plus the states' own start values (the same x0): what the
    plant FMU in the archive starts with, so its XML declares both the same."""
    return {**plant_parameters(params, x0),
            **{name: float(v) for name, v in zip(STATES, x0, strict=True)}}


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
        ET.SubElement(p, f"{{{SSV}}}{kind}", value=start_values.fmt(value))
    return xml_bytes(root)


#: the pressures the wire sensor model reads, plant output -> controller input
PRESSURES = (("p_A", "p_A"), ("p_B", "p_B"))


def sensor_parameters(run: RunSpec) -> tuple[dict[str, float | int | bool], str | None]:
    """The controller FMU's sensor-model start values for the run (estimator inside) and
    what of the run's sensor model is left out (None: nothing)."""
    spec = run.sensors
    if spec.wire:
        from ..can.contract import load_contract
        from ..can.sensors import SensorModel

        q = SensorModel(params=run.plant)
        c = load_contract()
        enc, pres = c.encoder, c.pressure
        pos, ang = (enc.signals[enc.index[n]] for n in ("Position", "Angle"))
        pa, pb = (pres.signals[pres.index[n]] for n in ("PressureA", "PressureB"))
        if not (pos.raw_min == ang.raw_min and pos.raw_max == ang.raw_max
                and pa.raw_min == pb.raw_min == 0 and pa.raw_max == pb.raw_max
                and pos.offset == ang.offset == pa.offset == pb.offset == 0.0
                and q.q_p == pb.scale):
            raise ExportError("the DBC's encoder or pressure signals differ from the wire "
                              "model of the controller FMU (equal ranges, no offset); "
                              "nothing written")
        return ({"sensors": 1, "q_x": q.q_x, "q_theta": q.q_theta, "q_p": q.q_p,
                 "A_p": float(run.plant.A_p), "count_min": float(pos.raw_min),
                 "count_max": float(pos.raw_max), "p_count_max": float(pa.raw_max)}, None)
    left_out = None
    if any(s > 0.0 for s in spec.noise):
        left_out = ("sensor noise is not reproduced: pendhil draws it from numpy's "
                    "generator stream (default_rng(seed)), which a C FMU would have to "
                    "reimplement to give the run's numbers; the system is exported without "
                    "noise")
    if not any(spec.resolution):
        return {}, left_out
    qx, qth, qf = (float(v) for v in spec.resolution)
    return {"sensors": 2, "q_x": qx, "q_theta": qth, "q_F": qf}, left_out


#: the change points DisturbanceSchedule.fmu holds (its config.h N_EDGES)
MAX_EDGES = 32


def disturbance_table(run: RunSpec, ts: float) -> dict[str, float | int | bool]:
    """The start values of DisturbanceSchedule.fmu for the run's pulses: its change points
    (``pendhil.scenario.build.DisturbanceSchedule``: 0 and every pulse's start and end,
    the sums of the pulses on from there) and the sample period ``Ts`` = ts."""
    from ..scenario.build import DisturbanceSchedule

    sched = DisturbanceSchedule(run.disturbances)
    if len(sched.edges) > MAX_EDGES:
        raise ExportError(f"run {run.label!r}: {len(sched.edges)} disturbance change points, "
                          f"DisturbanceSchedule.fmu holds {MAX_EDGES}; nothing written")
    values: dict[str, float | int | bool] = {"Ts": float(ts), "n": len(sched.edges)}
    for i, (edge, (f, tau)) in enumerate(zip(sched.edges, sched.values, strict=True), 1):
        values.update({f"t_edge[{i}]": float(edge), f"F_value[{i}]": float(f),
                       f"tau_value[{i}]": float(tau)})
    return values


#: ``--system-connectors``: the system's own inputs (name, unit or "" for Boolean, the
#: component they drive) and outputs (name, unit, the component they come from), so that
#: the loop is a block of a bigger system. The controller's Boolean inputs and u_applied,
#: the plant's disturbance inputs (then the enclosing system is their source: no schedule
#: component), the plant's states and acting force, the controller's output.
SYSTEM_INPUTS = (("F_dist", "N", "plant"), ("tau_dist", "N.m", "plant"),
                 ("fault", "", "controller"), ("reset", "", "controller"),
                 ("track", "", "controller"), ("u_applied", "V", "controller"))
SYSTEM_OUTPUTS = (*((s, UNITS[s], "plant") for s in STATES), ("F_a", "N", "plant"),
                  ("u", "V", "controller"))


def _connectors(parent: ET.Element, connectors: list[tuple[str, str, str]]) -> None:
    conns = ET.SubElement(parent, f"{{{SSD}}}Connectors")
    for cname, kind, unit in connectors:
        conn = ET.SubElement(conns, f"{{{SSD}}}Connector", name=cname, kind=kind)
        if unit:
            ET.SubElement(conn, f"{{{SSC}}}Real", unit=unit)
        else:
            ET.SubElement(conn, f"{{{SSC}}}Boolean")


def _component(elements: ET.Element, name: str, source: str,
               connectors: list[tuple[str, str, str]], ssv_file: str) -> None:
    c = ET.SubElement(elements, f"{{{SSD}}}Component", name=name,
                      type="application/x-fmu-sharedlibrary", source=source)
    _connectors(c, connectors)
    bindings = ET.SubElement(c, f"{{{SSD}}}ParameterBindings")
    ET.SubElement(bindings, f"{{{SSD}}}ParameterBinding", source=ssv_file)


def system_structure(name: str, ts: float, stop_time: float,
                     fed_back: tuple[tuple[str, str], ...] = FULL_STATE, *,
                     disturbance: bool = False, system_connectors: bool = False) -> bytes:
    """SystemStructure.ssd of the loop (see the module docstring); ``fed_back``: (plant
    output, controller input) pairs; ``disturbance``: with the schedule component;
    ``system_connectors``: the system's own connectors :data:`SYSTEM_INPUTS` and
    :data:`SYSTEM_OUTPUTS`, connected (excludes ``disturbance``)."""
    if disturbance and system_connectors:
        raise ValueError("the disturbance inputs come from the schedule or from the "
                         "system's connectors, not both")
    ext_in = {c: [(n, "input", u) for n, u, e in SYSTEM_INPUTS if e == c]
              for c in ("plant", "controller")} if system_connectors else {}
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", version="1.0", name=name,
                      generationTool="pendhil export system")
    system = ET.SubElement(root, f"{{{SSD}}}System", name=name)
    if system_connectors:
        _connectors(system, [(n, "input", u) for n, u, _ in SYSTEM_INPUTS]
                    + [(n, "output", u) for n, u, _ in SYSTEM_OUTPUTS])
    elements = ET.SubElement(system, f"{{{SSD}}}Elements")
    _component(elements, "plant", "resources/PneumaticPendulum.fmu",
               [("u", "input", "V")]
               + [(d, "input", UNITS[d]) for d in DISTURBANCES if disturbance]
               + ext_in.get("plant", [])
               + [(s, "output", UNITS[s]) for s in STATES]
               + [(o, "output", UNITS[o]) for o, _ in fed_back if o not in STATES]
               + ([("F_a", "output", "N")] if system_connectors
                  and "F_a" not in (o for o, _ in fed_back) else []),
               "resources/plant.ssv")
    _component(elements, "controller", "resources/StatePIController.fmu",
               [(i, "input", UNITS[i]) for _, i in fed_back] + ext_in.get("controller", [])
               + [("u", "output", "V")],
               "resources/controller.ssv")
    if disturbance:
        _component(elements, "disturbance", "resources/DisturbanceSchedule.fmu",
                   [(d, "output", UNITS[d]) for d in DISTURBANCES],
                   "resources/disturbance.ssv")
    connections = ET.SubElement(system, f"{{{SSD}}}Connections")
    for o, i in fed_back:
        ET.SubElement(connections, f"{{{SSD}}}Connection", startElement="plant",
                      startConnector=o, endElement="controller", endConnector=i)
    ET.SubElement(connections, f"{{{SSD}}}Connection", startElement="controller",
                  startConnector="u", endElement="plant", endConnector="u")
    for d in DISTURBANCES if disturbance else ():
        ET.SubElement(connections, f"{{{SSD}}}Connection", startElement="disturbance",
                      startConnector=d, endElement="plant", endConnector=d)
    if system_connectors:  # no startElement / endElement: the system's own connector
        for n, _, element in SYSTEM_INPUTS:
            ET.SubElement(connections, f"{{{SSD}}}Connection", startConnector=n,
                          endElement=element, endConnector=n)
        for n, _, element in SYSTEM_OUTPUTS:
            ET.SubElement(connections, f"{{{SSD}}}Connection", startElement=element,
                          startConnector=n, endConnector=n)
    dictionaries = ET.SubElement(system, f"{{{SSD}}}SignalDictionaries")
    ET.SubElement(dictionaries, f"{{{SSD}}}SignalDictionary", name="loop",
                  type="application/x-ssp-signal-dictionary", source=SIGNALS_FILE)
    unit_definitions(root, f"{{{SSD}}}Units", {u for u, _ in BASE_UNITS})
    exp = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime="0",
                        stopTime=start_values.fmt(stop_time))
    ann = ET.SubElement(ET.SubElement(exp, f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation",
                        type="com.opensimulationplatform")
    algo = ET.SubElement(ann, f"{{{OSP}}}Algorithm")
    ET.SubElement(algo, f"{{{OSP}}}FixedStepAlgorithm", baseStepSize=start_values.fmt(ts))
    return xml_bytes(root)


#: the parts of a scenario's loop the archive leaves out, and why
NOT_INCLUDED = {
    "sensor model": "without the estimator the six states are fed back exactly (pendhil's "
                    "full-state loop)",
}


def _plant_fmu(fmi: int) -> tuple[Path, str]:
    """The plant FMU to pack and where it came from ("env": ``$PENDHIL_FMU``)."""
    from ..fmu import FMU_NAME, fmi3_path, locate

    if fmi == 3:
        return fmi3_path(FMU_NAME)
    return locate()


def _pack(target: Path, scenario: Scenario, run: RunSpec, design: ControllerDesign,
          fed_back: tuple[tuple[str, str], ...],
          plant: Path, plant_values: dict[str, float | int | bool], fmi: int,
          notes: list[str], system_connectors: bool = False) -> None:
    """Write the archive (see :func:`export_system`)."""
    schedule = bool(run.disturbances) and not system_connectors
    with tempfile.TemporaryDirectory(prefix="pendhil-ssp-") as tmp:
        try:
            ctl = write_controller_fmu(design, Path(tmp) / "StatePIController.fmu", fmi=fmi)
        except ExportError as exc:
            raise ExportError(f"cannot write {target}: its temporary controller FMU: {exc}"
                              ) from None
        packed = plant
        if start_values.is_ours(plant):
            packed = Path(tmp) / "PneumaticPendulum.fmu"
            start_values.write_fmu(plant, packed, plant_values)
        else:
            notes.append(f"{plant} is not built on pendhil's glue: packed unchanged, the "
                         "run's plant values only in resources/plant.ssv")
        with atomic_output(target) as part, zipfile.ZipFile(part, "w",
                                                            zipfile.ZIP_DEFLATED) as z:
            write_entry(z, "SystemStructure.ssd",
                       system_structure(scenario.name, scenario.ts, scenario.duration,
                                        fed_back, disturbance=schedule,
                                        system_connectors=system_connectors))
            z.write(ctl, "resources/StatePIController.fmu")
            z.write(packed, "resources/PneumaticPendulum.fmu")
            write_entry(z, "resources/plant.ssv", ssv(plant_parameters(run.plant, run.x0)))
            write_entry(z, "resources/controller.ssv", ssv(design.parameters))
            write_entry(z, SIGNALS_FILE, signal_dictionary(loop_signals(fed_back,
                                                                    disturbance=schedule)))
            if schedule:
                from ..fmu import disturbance_template

                table = disturbance_table(run, scenario.ts)
                sched = Path(tmp) / "DisturbanceSchedule.fmu"
                start_values.write_fmu(disturbance_template(fmi), sched, table)
                z.write(sched, "resources/DisturbanceSchedule.fmu")
                write_entry(z, "resources/disturbance.ssv", ssv(table))


def export_system(scenario_name: str | None, run_label: str | None,
                  out: str | os.PathLike[str] = SSP_FILE, *,
                  estimator: str | None = "run", fmi: int = 2,
                  force: bool = False, system_connectors: bool = False
                  ) -> tuple[Path, dict[str, Any]]:
    """Write the SSP archive of one run (default: the first) to ``out`` (a file, or a
    directory for ``pendulum.ssp``; an existing file only with ``force``); returns its
    path and a summary (scenario, run, Ts, stop time, estimator, what is left out).

    ``estimator``: "run" (default) puts the run's own estimator, if it has one, inside
    the controller FMU; "kalman" or "luenberger" that one; "none" or None feeds back the
    plant's six states. ``fmi``: 2 or 3, the FMI version of both FMUs.
    ``system_connectors``: the system gets connectors of its own (:data:`SYSTEM_INPUTS`,
    :data:`SYSTEM_OUTPUTS`) so that it is a block of a bigger one; its disturbance inputs
    then come from outside (no schedule component). Valid SSP 1.0, run by fmpy; libcosim
    0.0.6 and Ecos 0.7.2 refuse such an SSD (fmu/README.md), hence an option.
    """
    if fmi not in (2, 3):
        raise ExportError(f"--fmi must be 2 or 3, got {fmi!r}")
    scenario, run = scenario_run(scenario_name, run_label)
    kind = run.estimator.type if estimator == "run" else estimator
    kind = None if kind in (None, "none") else kind
    design = design_of(scenario_name, run.label, kind)
    fed_back = MEASURED if kind is not None else FULL_STATE
    left_out: dict[str, str] = {}
    if kind is not None:
        sensor_values, noise = sensor_parameters(run)
        if noise is not None:
            left_out["sensor noise"] = noise
        if sensor_values:
            design = dataclasses.replace(
                design, parameters={**design.parameters, **sensor_values},
                record={**design.record, "sensors": sensor_values})
        if sensor_values.get("sensors") == 1:
            fed_back = MEASURED + PRESSURES
    elif run.sensors.wire or any(run.sensors.resolution) or any(run.sensors.noise):
        left_out["sensor model"] = NOT_INCLUDED["sensor model"]
    plant, found = _plant_fmu(fmi)
    plant_values = plant_start_values(run.plant, run.x0)
    what = (f"the plant FMU ($PENDHIL_FMU={os.environ.get('PENDHIL_FMU')})"
            if found == "env" else "the plant FMU")
    needed = ["u", *STATES, *(o for o, _ in fed_back), *plant_values]
    if run.disturbances or system_connectors:
        needed += DISTURBANCES
    if system_connectors:
        needed.append("F_a")
    check_fmu(plant, needed, what=what)
    if system_connectors and run.disturbances:
        left_out["disturbances"] = ("the system's inputs F_dist and tau_dist drive the "
                                    "plant (--system-connectors): the enclosing system is "
                                    "their source, the run's schedule is not in the archive")
    target = output_path(out, SSP_FILE, force=force)
    notes: list[str] = []
    try:
        _pack(target, scenario, run, design, fed_back, plant, plant_values, fmi, notes,
              system_connectors)
    except OSError as exc:  # the temporary FMUs (the archive itself: atomic_output)
        raise ExportError(f"cannot write {target}: {exc.strerror or exc}; "
                          "nothing written") from None
    return target, {"path": target, "scenario": scenario.name, "run": run.label,
                    "ts": scenario.ts, "stop_time": scenario.duration, "fmi": fmi,
                    "estimator": kind or "none", "fed_back": [list(p) for p in fed_back],
                    "disturbance": bool(run.disturbances) and not system_connectors,
                    "system_connectors": system_connectors,
                    "not_included": left_out, "notes": notes}
