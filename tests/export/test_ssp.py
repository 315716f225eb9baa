"""``pendhil export system``: the SSP archive's structure, and two masters that are not
pendhil — libcosim (libcosimpy) and Ecos (ecospy, needs Debian's libtbb12) — running it
against a pure-Python loop of the same system (pendhil.control.StatePI + the plant FMU
through fmpy).

libcosim's fixed-step algorithm steps all slaves over [t_k, t_k+1] in parallel with the
inputs transferred at t_k (Jacobi): the controller sees x_k and computes u_k, but the plant
integrates [t_k, t_k+1] with u_{k-1}, the controller output transferred at t_k. pendhil's
own loop is sequential (Gauss-Seidel: u_k acts on [t_k, t_k+1]). So libcosim's loop has
one period more delay; the reference loop here uses the same (Jacobi) order and must
agree to 1e-9. The Gauss-Seidel loop differs by the effect of that one-step delay.

Not bit-identical: libcosim hands the FMUs t_k = k·Ts converted from integer nanoseconds,
FmuPlant the running sum of Ts; the plant's adaptive solver ends its last internal step
at t_k + Ts, so the two differ at round-off level (measured ≤ 1e-12 in θ and x, ≤ 1e-10 in u
with Stribeck stick-slip). Ecos steps in the same Jacobi order and hands the FMUs the
running sum of its step as time, like FmuPlant: its loop equals the reference exactly.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

import pytest

from pendhil.cosim.plant import FmuPlant
from pendhil.export.controller import scenario_run
from pendhil.export.ssp import PARAMETER_SET, SSD, SSV, STATES, export_system
from pendhil.fmu import fmu_path
from pendhil.scenario import build_controller

N_STEPS = 3000


def test_archive_holds_the_system_both_fmus_and_parameter_sets(tmp_path):
    path, doc = export_system("saturation", "clamping", tmp_path / "pendulum.ssp")
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
        plant_ssv = ET.fromstring(z.read("resources/plant.ssv"))
    assert {"SystemStructure.ssd", "resources/StatePIController.fmu",
            "resources/PneumaticPendulum.fmu", "resources/plant.ssv",
            "resources/controller.ssv"} <= names
    assert ssd.get("version") == "1.0"
    comps = {c.get("name"): c.get("source") for c in ssd.iter(f"{{{SSD}}}Component")}
    assert comps == {"plant": "resources/PneumaticPendulum.fmu",
                     "controller": "resources/StatePIController.fmu"}
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in ssd.iter(f"{{{SSD}}}Connection")}
    assert conns == {("plant", s, "controller", s) for s in STATES} | {
        ("controller", "u", "plant", "u")}
    params = {p.get("name"): p[0].get("value") for p in plant_ssv.iter(f"{{{SSV}}}Parameter")}
    assert float(params["theta_start"]) == 0.05 and params["friction"] == "1"
    assert doc["run"] == "clamping" and doc["ts"] == 0.001


def _libcosim_run(ssp: str, ts: float, n: int) -> list[tuple[float, float, float]]:
    cosim = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)

    ex = cosim.CosimExecution.from_ssp_file(ssp, step_size=round(ts * 1e9))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    plant = ex.slave_index_from_instance_name("plant")
    ctl = ex.slave_index_from_instance_name("controller")
    pv = {v.name.decode(): v.reference for v in ex.slave_variables(plant)}
    cv = {v.name.decode(): v.reference for v in ex.slave_variables(ctl)}
    out = []
    for _ in range(n):
        assert ex.step(1)
        theta, x = obs.last_real_values(plant, [pv["theta"], pv["x"]])
        (u,) = obs.last_real_values(ctl, [cv["u"]])
        out.append((theta, x, u))
    return out


def _ecos_run(ssp: str, ts: float, n: int) -> list[tuple[float, float, float]]:
    try:
        from ecospy import EcosSimulation
    except (ImportError, OSError) as exc:  # OSError: libtbb12 missing
        pytest.skip(f"ecospy unavailable: {exc}")
    sim = EcosSimulation(ssp_path=ssp, step_size=ts)
    try:
        sim.init(parameter_set=PARAMETER_SET)
        out = []
        for _ in range(n):
            sim.step()
            out.append((sim.get_real("plant::theta"), sim.get_real("plant::x"),
                        sim.get_real("controller::u")))
        sim.terminate()
    finally:
        sim.free()
    return out


def _python_run(scenario: str, label: str, n: int, *, jacobi: bool):
    sc, run = scenario_run(scenario, label)
    block, _ = build_controller(run, sc.ts)
    out = []
    with FmuPlant(run.plant, fmu_path(), start=dict(zip(STATES, run.x0, strict=True))) as p:
        x = run.x0
        u_prev = block.u  # the controller's output before its first step (u_safe)
        for _ in range(n):
            u = block.step(x)
            p.set_input(u_prev if jacobi else u)
            p.step(sc.ts)
            x = p.state()
            u_prev = u
            out.append((x[2], x[0], u))
    return out


@pytest.mark.parametrize(("scenario", "label"), [
    ("saturation", "clamping"),  # θ0 = 0.05 rad: the output saturates
    ("saturation", "back-calculation"),
    ("friction", "state-pi"),  # Stribeck friction, stick-slip events in the plant
])
@pytest.mark.parametrize("master", ["libcosim", "ecos"])
def test_master_runs_the_ssp_like_the_python_loop(tmp_path, scenario, label, master):
    path, doc = export_system(scenario, label, tmp_path / "pendulum.ssp")
    run = _libcosim_run if master == "libcosim" else _ecos_run
    got = run(str(path), doc["ts"], N_STEPS)
    ref = _python_run(scenario, label, N_STEPS, jacobi=True)
    worst = [max(abs(g[i] - r[i]) for g, r in zip(got, ref, strict=True)) for i in range(3)]
    assert max(worst) <= 1e-9, f"max |{master} - python| (theta, x, u) = {worst}"
    # the loop really moved: not a trivially quiet run
    assert max(abs(r[2]) for r in ref) > 0.01
    # and the sequential order is a different (one period less delayed) loop
    seq = _python_run(scenario, label, N_STEPS, jacobi=False)
    assert max(abs(s[2] - r[2]) for s, r in zip(seq, ref, strict=True)) > 1e-6
