"""DisturbanceSchedule.fmu (fmu/DisturbanceSchedule): a scenario's pulses as outputs. Its
outputs at every communication point equal pendhil's own schedule
(pendhil.scenario.build.DisturbanceSchedule.at at k·Ts) in fmpy, FMI 2.0 and 3.0 alike;
the template validates against the official FMI schemas; a bad table is refused at
initialisation with a message; the value references match config.h.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import fmpy
import pytest

from pendhil.export import start_values
from pendhil.export.controller import scenario_run
from pendhil.export.ssp import disturbance_table
from pendhil.fmu import disturbance_template
from pendhil.scenario.build import DisturbanceSchedule
from pendhil.scenario.spec import Disturbance

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "export"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from official_schemas import assert_fmu_file_valid  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / "fmu" / "DisturbanceSchedule" / "config.h"
TS = 0.001


def _run(fmu: Path, n: int, **kw):
    r = fmpy.simulate_fmu(str(fmu), stop_time=n * TS, output_interval=TS, step_size=TS,
                          output=["F_dist", "tau_dist"], **kw)
    return r["time"], r["F_dist"], r["tau_dist"]


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_template_validates_and_outputs_zero(fmi):
    fmu = disturbance_template(fmi)
    assert assert_fmu_file_valid(fmu, "DisturbanceSchedule.fmu") == f"{fmi}.0"
    _, F, tau = _run(fmu, 50)
    assert not F.any() and not tau.any()


@pytest.mark.parametrize("fmi", [2, 3])
def test_outputs_equal_pendhils_schedule_at_every_step(tmp_path, fmi):
    """Overlapping pulses of both kinds, edges off the sample grid and on it: each output
    sample equals DisturbanceSchedule.at(k·Ts) exactly."""
    pulses = (Disturbance("torque", 0.0105, 0.02, 0.003),
              Disturbance("force", 0.02, 0.0301, -2.5),
              Disturbance("torque", 0.025, 0.01, -0.001),
              Disturbance("force", 0.07, 0.001, 4.0))
    _, run = scenario_run("default", None)
    run = type(run)(**{**run.__dict__, "disturbances": pulses})
    fmu = tmp_path / "sched.fmu"
    start_values.write_fmu(disturbance_template(fmi), fmu, disturbance_table(run, TS))
    assert_fmu_file_valid(fmu, "the scenario's schedule")
    t, F, tau = _run(fmu, 100)
    sched = DisturbanceSchedule(pulses)
    want = [sched.at(k * TS) for k in range(len(t))]
    assert [float(v) for v in F] == [w[0] for w in want]
    assert [float(v) for v in tau] == [w[1] for w in want]
    assert {float(v) for v in F} == {0.0, -2.5, 4.0}
    assert {round(float(v), 12) for v in tau} == {0.0, 0.003, 0.002, -0.001}  # summed


@pytest.mark.parametrize(("values", "message"), [
    ({"n": 2, "t_edge[1]": 0.5, "t_edge[2]": 0.5}, "t_edge must increase strictly"),
    ({"n": 33}, "must be 0..32"),
    ({"Ts": -1.0}, "Ts must be >= 0"),
])
def test_a_bad_table_is_refused_at_initialisation(values, message):
    logged = []

    def logger(_env, _name, status, _cat, msg):
        logged.append(msg.decode())

    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        fmpy.simulate_fmu(str(disturbance_template(2)), stop_time=0.01, step_size=TS,
                          start_values=values, logger=logger, debug_logging=True)
    assert any(message in m for m in logged), logged


def test_value_references_match_the_c_enum():
    md = fmpy.read_model_description(str(disturbance_template(2)))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    enum = dict(re.findall(r"vr_(\w+?)1? = (\d+)", CONFIG.read_text()))
    assert refs["F_dist"] == 0 and refs["tau_dist"] == 1
    assert refs["Ts"] == int(enum["Ts"]) and refs["n"] == int(enum["n"])
    for name, base in (("t_edge", 100), ("F_value", 200), ("tau_value", 300)):
        assert int(enum[name]) == base
        assert [refs[f"{name}[{i}]"] for i in range(1, 33)] == list(range(base, base + 32))


def test_fmi3_description_is_generated_from_the_fmi2_one(tmp_path):
    import importlib.util
    import shutil

    repo = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("description",
                                                  repo / "fmu" / "fmi3" / "description.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    src = repo / "fmu" / "DisturbanceSchedule"
    shutil.copy(src / "modelDescription.xml", tmp_path / "modelDescription.xml")
    mod.write(tmp_path)
    for name in ("modelDescription3.xml", "buildDescription.xml"):
        assert (tmp_path / name).read_text() == (src / name).read_text(), \
            "run: python fmu/fmi3/description.py fmu/DisturbanceSchedule"


def test_the_exported_schedule_starts_at_its_xml_start_values(tmp_path):
    """An importer that ignores parameter bindings (and sets no start values) still runs
    the run's schedule: the binary of the schedule in ``export system``'s archive starts
    at the table its XML declares (start values in resources/start_values.txt)."""
    from fmpy.fmi2 import FMU2Slave

    _, run = scenario_run("default", None)
    fmu = tmp_path / "sched.fmu"
    table = disturbance_table(run, TS)
    start_values.write_fmu(disturbance_template(2), fmu, table)
    md = fmpy.read_model_description(str(fmu))
    unzipped = fmpy.extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
    slave.instantiate()
    try:
        for v in md.modelVariables:
            if v.start is None:
                continue
            if v.type == "Real":
                assert slave.getReal([v.valueReference])[0] == float(v.start), v.name
            else:
                assert slave.getInteger([v.valueReference])[0] == int(v.start), v.name
        assert slave.getInteger([20])[0] == table["n"] == 3
        assert slave.getReal([300, 301, 302]) == [0.0, 0.003, 0.0]  # the 4 s pulse
    finally:
        slave.freeInstance()


@pytest.mark.skipif(__import__("shutil").which("cmake") is None, reason="needs CMake")
@pytest.mark.parametrize("fmi", [2, 3])
def test_a_rebuild_from_its_sources_is_the_same_fmu(tmp_path, fmi):
    """fmpy's create_cmake_project recompiles the exported schedule from its sources/
    (FMI 2.0: SourceFiles, FMI 3.0: buildDescription.xml); the rebuilt FMU exports the
    same FMI functions and gives the same outputs (tests/fmu/test_fmu_rebuild.py's tools)."""
    from helpers.fmu_rebuild import exports as _exports
    from helpers.fmu_rebuild import rebuild as _rebuild

    _, run = scenario_run("default", None)
    shipped = tmp_path / "sched.fmu"
    start_values.write_fmu(disturbance_template(fmi), shipped, disturbance_table(run, TS))
    rebuilt = _rebuild(shipped, tmp_path)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert _exports(rebuilt, tmp_path / "a") == _exports(shipped, tmp_path / "b")
    got, want = _run(rebuilt, 4100), _run(shipped, 4100)
    assert all((g == w).all() for g, w in zip(got, want, strict=True))
    assert want[2].max() == 0.003  # the pulse is in both
