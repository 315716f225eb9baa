"""``pendhil export system``: the SSP archive validates against the official SSP 1.0 and
FMI schemas, and four masters that are not pendhil — fmpy's SSP simulator, libcosim
(libcosimpy), Ecos (ecospy, needs Debian's libtbb12) — run it like a pure-Python loop of
the same system (pendhil.control.StatePI [+ Estimator] and the plant FMU through fmpy).

libcosim's fixed-step algorithm steps all slaves over [t_k, t_k+1] in parallel with the
inputs transferred at t_k (Jacobi): the controller sees x_k and computes u_k, but the plant
integrates [t_k, t_k+1] with u_{k-1}, the controller output transferred at t_k. pendhil's
own loop is sequential (Gauss-Seidel: u_k acts on [t_k, t_k+1]). So libcosim's loop has
one period more delay; the reference loop here uses the same (Jacobi) order and must
agree to 1e-9. The Gauss-Seidel loop differs by the effect of that one-step delay. Ecos
steps in the same order. fmpy's ``simulate_ssp`` does too, except that every connector
starts at 0 (its first controller step sees x = 0, not the plant's x0) and it ignores the
SSD's parameter bindings and default experiment: the run's values reach it as the start
values of both FMUs in the archive (their XML and resources/start_values.txt).

Not bit-identical: libcosim hands the FMUs t_k = k·Ts converted from integer nanoseconds,
FmuPlant the running sum of Ts; the plant's adaptive solver ends its last internal step
at t_k + Ts, so the two differ at round-off level (measured ≤ 1e-12 in θ and x, ≤ 1e-10 in u
with Stribeck stick-slip). Ecos and fmpy hand the FMUs the running sum of the step, like
FmuPlant: their loops equal the reference exactly.

libcosim is run in a subprocess: before the SSD put its step annotation where the SSP
schema wants it, ``CosimExecution.from_ssp_file`` without a step size crashed the process.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import pytest
from official_schemas import assert_ssp_valid

from helpers.ecos import ecos_steps
from pendhil.cosim.plant import FmuPlant
from pendhil.cosim.rig import WireSensors
from pendhil.export import start_values
from pendhil.export.controller import scenario_run
from pendhil.export.ssp import (
    MEASURED,
    PARAMETER_SET,
    PRESSURES,
    SSD,
    SSV,
    STATES,
    SYSTEM_INPUTS,
    SYSTEM_OUTPUTS,
    export_system,
)
from pendhil.fmu import fmu_path
from pendhil.loop import Measurement
from pendhil.scenario import build_controller, build_estimator
from pendhil.scenario.build import DisturbanceSchedule

N_STEPS = 3000


def test_archive_holds_the_system_both_fmus_and_parameter_sets(tmp_path):
    path, doc = export_system("saturation", "clamping", tmp_path / "pendulum.ssp")
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
        plant_ssv = ET.fromstring(z.read("resources/plant.ssv"))
    assert {"SystemStructure.ssd", "resources/StatePIController.fmu",
            "resources/PneumaticPendulum.fmu", "resources/plant.ssv",
            "resources/controller.ssv", "resources/signals.ssb"} <= names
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
    assert doc["run"] == "clamping" and doc["ts"] == 0.001 and doc["estimator"] == "none"
    assert doc["not_included"] == {} and not doc["disturbance"]  # no sensors, no pulses


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize(("scenario", "label"), [("saturation", "clamping"),
                                                 ("default", None)])  # kalman inside
def test_every_archive_validates_against_the_official_schemas(tmp_path, fmi, scenario, label):
    path, doc = export_system(scenario, label, tmp_path / "p.ssp", fmi=fmi)
    # plant, controller and, with pulses (default), the disturbance schedule
    assert assert_ssp_valid(path, tmp_path) == [f"{fmi}.0"] * (3 if doc["disturbance"] else 2)
    assert doc["fmi"] == fmi


# ---- the masters ---------------------------------------------------------------------

_LIBCOSIM = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.WARNING)
ssp, n, step = sys.argv[1], int(sys.argv[2]), sys.argv[3]
ex = (CosimExecution.from_ssp_file(ssp, step_size=int(step)) if step
      else CosimExecution.from_ssp_file(ssp))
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
print("RESULT " + json.dumps(out))
"""


def _libcosim_run(ssp: str, ts: float, n: int, *, step: bool = True
                  ) -> list[tuple[float, float, float]]:
    pytest.importorskip("libcosimpy.CosimExecution")
    proc = subprocess.run([sys.executable, "-c", _LIBCOSIM, ssp, str(n),
                           str(round(ts * 1e9)) if step else ""],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"libcosim died (status {proc.returncode}): {proc.stderr[-2000:]}"
    line = next(s for s in proc.stdout.splitlines() if s.startswith("RESULT "))
    return [tuple(r) for r in json.loads(line[7:])]


def _ecos_run(ssp: str, ts: float, n: int) -> list[tuple[float, ...]]:
    try:
        from ecospy import EcosSimulation
    except (ImportError, OSError) as exc:  # OSError: libtbb12 missing
        pytest.skip(f"ecospy unavailable: {exc}")
    return ecos_steps(lambda: EcosSimulation(ssp_path=ssp, step_size=ts), PARAMETER_SET, n,
                      ("plant::theta", "plant::x", "controller::u"))


def _fmpy_run(ssp: str, ts: float, n: int) -> list[tuple[float, float, float]]:
    from fmpy.ssp.simulation import simulate_ssp

    # no parameter_set: the bindings are ignored, the FMUs' start values hold the run
    r = simulate_ssp(ssp, stop_time=(n - 0.5) * ts, step_size=ts)
    assert len(r) == n
    return list(zip(r["plant.theta"], r["plant.x"], r["controller.u"], strict=True))


def _python_run(scenario: str, label: str | None, n: int, *, jacobi: bool,
                estimator: str | None = None, zero_start: bool = False):
    """The loop in Python: Jacobi (u_{k-1} on [t_k, t_k+1]) or sequential order; with
    ``estimator`` the observer of the run's settings of that kind on y = [x, θ, F] and the
    block's previous output; ``zero_start``: the controller's first input is 0 (fmpy)."""
    sc, run = scenario_run(scenario, label)
    block, _ = build_controller(run, sc.ts)
    est = None
    if estimator is not None:
        spec = dataclasses.replace(run.estimator, type=estimator)
        est = build_estimator(dataclasses.replace(run, estimator=spec), sc.ts).estimator
    out = []
    with FmuPlant(run.plant, fmu_path(), start=dict(zip(STATES, run.x0, strict=True))) as p:
        x = (0.0,) * 6 if zero_start else run.x0
        u_prev = block.u  # the controller's output before its first step (u_safe)
        for k in range(n):
            if est is not None:  # y = [x, θ, F_a]: the plant's F_a output, as connected
                f_a = 0.0 if zero_start and k == 0 else p.get("F_a")
                x = est.update(Measurement(k * sc.ts, x[0], x[2], f_a, valid=True), u_prev)
            u = block.step(x)
            p.set_input(u_prev if jacobi else u)
            p.step(sc.ts)
            x = p.state()
            u_prev = u
            out.append((x[2], x[0], u))
    return out


def _worst(got, ref) -> list[float]:
    return [max(abs(g[i] - r[i]) for g, r in zip(got, ref, strict=True)) for i in range(3)]


MASTERS = {"libcosim": _libcosim_run, "ecos": _ecos_run, "fmpy": _fmpy_run}


@pytest.mark.parametrize(("scenario", "label"), [
    ("saturation", "clamping"),  # θ0 = 0.05 rad: the output saturates
    ("saturation", "back-calculation"),
    ("friction", "state-pi"),  # Stribeck friction, stick-slip events in the plant
])
@pytest.mark.parametrize("master", list(MASTERS))
def test_master_runs_the_ssp_like_the_python_loop(tmp_path, scenario, label, master):
    path, doc = export_system(scenario, label, tmp_path / "pendulum.ssp")
    got = MASTERS[master](str(path), doc["ts"], N_STEPS)
    ref = _python_run(scenario, label, N_STEPS, jacobi=True, zero_start=master == "fmpy")
    worst = _worst(got, ref)
    assert max(worst) <= 1e-9, f"max |{master} - python| (theta, x, u) = {worst}"
    # the loop really moved: not a trivially quiet run
    assert max(abs(r[2]) for r in ref) > 0.01
    # and the sequential order is a different (one period less delayed) loop
    seq = _python_run(scenario, label, N_STEPS, jacobi=False)
    assert max(abs(s[2] - r[2]) for s, r in zip(seq, ref, strict=True)) > 1e-6


def test_libcosim_takes_the_step_size_from_the_ssd(tmp_path):
    """No explicit step size: libcosim reads the OSP FixedStepAlgorithm annotation of the
    DefaultExperiment (a crash before the fix), and runs the same loop as with one."""
    path, doc = export_system("saturation", "back-calculation", tmp_path / "pendulum.ssp")
    got = _libcosim_run(str(path), doc["ts"], 500, step=False)
    ref = _libcosim_run(str(path), doc["ts"], 500, step=True)
    assert got == ref


def _scenario_loop(scenario: str, n: int, *, jacobi: bool, zero_start: bool = False):
    """The scenario's whole loop in Python, as ``pendhil sim`` runs it: the run's estimator
    on y measured by the wire's quantiser (WireSensors on the plant's outputs), the
    disturbance schedule sampled at k·Ts (DisturbanceSchedule.at), Jacobi or sequential
    order (sequential: the numbers of ``pendhil sim``); ``zero_start``: the first y is
    measured from all-zero outputs (fmpy's connectors start at 0)."""
    sc, run = scenario_run(scenario, None)
    block, _ = build_controller(run, sc.ts)
    est = build_estimator(run, sc.ts).estimator
    assert est is not None and run.sensors.wire and run.disturbances
    sched = DisturbanceSchedule(run.disturbances)
    wire = WireSensors(run.plant)
    out = []
    with FmuPlant(run.plant, fmu_path(), start=dict(zip(STATES, run.x0, strict=True))) as p:
        u_prev = block.u
        for k in range(n):
            o = p.outputs()
            y = wire.measure_outputs((0.0,) * len(o) if zero_start and k == 0 else o, 0.0)
            x = est.update(Measurement(k * sc.ts, *y, valid=True), u_prev)
            u = block.step(x)
            p.set_input(u_prev if jacobi else u, *sched.at(k * sc.ts))
            p.step(sc.ts)
            s = p.state()
            u_prev = u
            out.append((s[2], s[0], u))
    return out


#: max |master − Jacobi loop| (θ rad, x m, u V) over the default scenario's 8 s. Ecos and
#: fmpy hand the FMUs the same times as FmuPlant: equal. libcosim's integer-nanosecond
#: times move the plant by ~1e-15, which the wire's quantiser turns into an encoder count
#: now and then (measured 2.6e-4 rad, 1.1e-4 m, 0.036 V at the worst step)
DEFAULT_BOUNDS = {"ecos": (0.0, 0.0, 0.0), "fmpy": (0.0, 0.0, 0.0),
                  "libcosim": (1e-3, 5e-4, 0.1)}


@pytest.mark.parametrize("master", list(MASTERS))
def test_the_default_scenario_is_its_loop_in_every_master(tmp_path, master):
    """``export system --scenario default`` is that scenario's loop: Kalman filter and the
    wire's quantiser inside the controller FMU (the plant's x, θ, p_A, p_B into it), the
    torque pulse at 4 s from DisturbanceSchedule.fmu into the plant. Each master equals the
    Python loop of the same (Jacobi) order within DEFAULT_BOUNDS and balances like
    ``pendhil sim --scenario default`` (the sequential loop): the pulse's peak θ within 1 %
    (measured 0.0139443 against 0.0138962 rad), settled at the end."""
    path, doc = export_system("default", None, tmp_path / "pendulum.ssp")
    assert doc["estimator"] == "kalman" and doc["disturbance"] and doc["not_included"] == {}
    assert doc["fed_back"] == [list(p) for p in MEASURED + PRESSURES]
    n = 8000
    got = MASTERS[master](str(path), doc["ts"], n)
    ref = _scenario_loop("default", n, jacobi=True, zero_start=master == "fmpy")
    worst = _worst(got, ref)
    assert all(w <= b for w, b in zip(worst, DEFAULT_BOUNDS[master], strict=True)), (
        f"max |{master} - python| (theta, x, u) = {worst}")
    seq = _scenario_loop("default", n, jacobi=False)
    pulse = int(4.0 / doc["ts"])
    peak, peak_seq = (max(abs(r[0]) for r in rows[pulse:]) for rows in (got, seq))
    assert abs(peak - peak_seq) <= 0.01 * peak_seq, (peak, peak_seq)
    assert peak > 0.01  # the pulse really arrived: without it θ stays below 1e-3 rad
    assert max(abs(r[0]) for r in got[-1000:]) < 1e-3  # settled over the last second


def test_without_its_pulse_the_default_loop_stays_quiet(tmp_path):
    """The schedule FMU is what moves the pendulum at 4 s: the same archive with the
    schedule's table emptied (n = 0) stays settled in Ecos after 4 s."""
    path, doc = export_system("default", None, tmp_path / "pendulum.ssp")
    quiet = tmp_path / "quiet.ssp"
    with zipfile.ZipFile(path) as z, zipfile.ZipFile(quiet, "w") as out:
        for item in z.namelist():
            data = z.read(item)
            if item == "resources/DisturbanceSchedule.fmu":
                src, dst = tmp_path / "d.fmu", tmp_path / "d0.fmu"
                src.write_bytes(data)
                start_values.write_fmu(src, dst, {"n": 0})
                data = dst.read_bytes()
            elif item == "resources/disturbance.ssv":
                data = data.replace(b'name="n"><ssv:Integer value="3" />',
                                    b'name="n"><ssv:Integer value="0" />')
            out.writestr(item, data)
    got = _ecos_run(str(quiet), doc["ts"], 6000)
    assert max(abs(r[0]) for r in got[4000:]) < 1e-3


@pytest.mark.parametrize(("scenario", "label"), [("saturation", "back-calculation"),
                                                 ("default", None)])
def test_ecos_runs_the_fmi3_system_like_the_fmi2_one(tmp_path, scenario, label):
    """The FMI 3.0 archive (both FMUs FMI 3.0): Ecos's loop equals the FMI 2.0 one
    exactly (libcosimpy 0.0.6 loads no FMI 3.0 FMU, fmpy's simulate_ssp only FMI 1/2)."""
    p2, doc = export_system(scenario, label, tmp_path / "p2.ssp", fmi=2)
    p3, _ = export_system(scenario, label, tmp_path / "p3.ssp", fmi=3)
    assert _ecos_run(str(p3), doc["ts"], N_STEPS) == _ecos_run(str(p2), doc["ts"], N_STEPS)


# ---- --system-connectors: the loop as a block of a bigger system ----------------------


@pytest.mark.parametrize("fmi", [2, 3])
def test_system_connectors_are_valid_ssp(tmp_path, fmi):
    path, doc = export_system("default", None, tmp_path / "ext.ssp", fmi=fmi,
                              system_connectors=True)
    assert assert_ssp_valid(path, tmp_path) == [f"{fmi}.0"] * 2  # no schedule component
    assert doc["system_connectors"] and not doc["disturbance"]
    assert "disturbances" in doc["not_included"]
    with zipfile.ZipFile(path) as z:
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
    system = ssd.find(f"{{{SSD}}}System")
    own = {(c.get("name"), c.get("kind")) for c in system.find(f"{{{SSD}}}Connectors")}
    assert own == {(n, "input") for n, _, _ in SYSTEM_INPUTS} | {
        (n, "output") for n, _, _ in SYSTEM_OUTPUTS}
    assert {"fault", "reset", "track", "u_applied", "F_dist", "tau_dist"} <= {
        n for n, k in own if k == "input"}


def test_fmpy_runs_the_block_driven_from_outside_like_the_flat_loop(tmp_path):
    """The block's disturbance inputs driven by fmpy's ``input`` with the scenario's
    schedule give exactly the flat archive's run (whose DisturbanceSchedule.fmu drives the
    plant); the system's outputs are the components'. fmpy applies the connections after
    each step, so the input function is read one step ahead (t + Ts) to reach the plant
    over the same interval as the schedule FMU's output at t + Ts."""
    from fmpy.ssp.simulation import simulate_ssp

    flat, doc = export_system("default", None, tmp_path / "flat.ssp")
    ext, _ = export_system("default", None, tmp_path / "ext.ssp", system_connectors=True)
    _, run = scenario_run("default", None)
    sched = DisturbanceSchedule(run.disturbances)
    ts, n = doc["ts"], 4500
    a = simulate_ssp(str(flat), stop_time=(n - 0.5) * ts, step_size=ts)
    b = simulate_ssp(str(ext), stop_time=(n - 0.5) * ts, step_size=ts,
                     input={"F_dist": lambda t: sched.at(t + ts)[0],
                            "tau_dist": lambda t: sched.at(t + ts)[1]})
    for name in ("plant.theta", "plant.x", "controller.u"):
        assert list(a[name]) == list(b[name]), name
    assert list(b["theta"]) == list(b["plant.theta"]) and list(b["u"]) == list(b["controller.u"])
    assert max(abs(v) for v in b["theta"][4000:]) > 0.01  # the pulse came from outside


def test_system_connectors_cli(tmp_path):
    out = tmp_path / "ext.ssp"
    proc = subprocess.run([sys.executable, "-m", "pendhil", "export", "system",
                           "--system-connectors", "--out", str(out), "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["system_connectors"] is True
