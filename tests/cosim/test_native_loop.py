"""The native loop (``native/loop.c``) against the Python loop, the reference.

Every run of every shipped scenario, a plant behind ``--fmu/--map`` with scale and offset,
the controller FMU, a delay line, an FMU that fails mid-run and a recorded session: the
two loops give the same numbers bit for bit (``np.array_equal``, not approx) — the C code
does the Python expressions' IEEE operations in the same order, without fused
multiply-add. The Python loop's own correctness is tested elsewhere (analytic closed loop,
fmpy, libcosim, Ecos); this file tests that the C loop is the same loop.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from helpers.renamed_fmu import MAP, RENAME, renamed_copy
from helpers.scenarios import TINY_SWEEP
from pendhil.cli import main
from pendhil.cosim.master import map_fmu, prepare, run_built
from pendhil.cosim.native import unsupported
from pendhil.cosim.session import RunResult, SimSession, simulate
from pendhil.export.fmu_controller import fmu_plan
from pendhil.log import open_session
from pendhil.scenario import load_scenario, shipped_scenarios

ARRAYS = ("t", "X", "u", "u_req", "w", "flags", "outputs", "xhat")


def assert_same(a: RunResult, b: RunResult) -> None:
    """Two runs' arrays, status, message and metrics equal exactly (NaN where NaN)."""
    for f in ARRAYS:
        va, vb = getattr(a, f), getattr(b, f)
        assert (va is None) == (vb is None), f
        if va is not None:
            assert va.dtype == vb.dtype and va.shape == vb.shape, f
            assert np.array_equal(va, vb, equal_nan=True), f"{a.label}: {f} differs"
    assert (a.status, a.message, a.samples) == (b.status, b.message, b.samples)
    assert json.dumps(a.metrics, sort_keys=True) == json.dumps(b.metrics, sort_keys=True)


def both(scenario: Any, fmu: Any = None, **kw: Any) -> list[tuple[RunResult, RunResult]]:
    """Every run of the scenario with each loop (each on its own freshly built runs)."""
    out = {}
    for loop in ("python", "native"):
        plan = prepare(scenario, fmu)
        out[loop] = [run_built(scenario, b, fmu=plan.fmu, record=False, loop=loop, **kw)
                     for b in plan.runs]
    return list(zip(out["python"], out["native"], strict=True))


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_run_gives_the_same_numbers(name: str) -> None:
    sc = load_scenario(name)
    for a, b in both(sc):
        assert_same(a, b)


def test_every_shipped_run_is_native() -> None:
    """No shipped run falls back to the Python loop."""
    for name in shipped_scenarios():
        for built in prepare(load_scenario(name)).runs:
            with SimSession(built) as session:
                assert unsupported(session) is None, (name, built.run.label)


@pytest.mark.parametrize("scenario", ["default", "friction", "measured-output"])
def test_mapped_plant_with_scale_and_offset(tmp_path: Path, scenario: str) -> None:
    """Any FMI 2.0 CS plant: a renamed plant whose u, theta, F and p_A cross the boundary
    scaled and offset, read by the value references the names resolve to."""
    fmu = renamed_copy(tmp_path, RENAME)
    text = (MAP.replace("pend.phi", "pend.phi*4+0.5").replace("valve_cmd", "valve_cmd*0.25")
            .replace("cyl.force", "cyl.force*-2+1").replace("chamber.pA", "chamber.pA*1e-3"))
    sc = load_scenario(scenario)
    pairs = both(sc, map_fmu(fmu, text))
    for a, b in pairs:
        assert_same(a, b)
    # and the mapping is applied: the loop's theta starts at the scenario's theta0
    assert pairs[0][1].X[0, 2] == pytest.approx(sc.runs[0].x0[2], abs=1e-15)


def test_fmu_error_mid_run_is_reported_alike(tmp_path: Path) -> None:
    """u sent as u / 1e-320 overflows to inf: the FMU refuses it (fmi2SetReal Error); both
    loops stop at the same step with the same message, the steps before kept."""
    fmu = renamed_copy(tmp_path, RENAME)
    mf = map_fmu(fmu, MAP.replace("valve_cmd", "valve_cmd*1e-320"))
    ((a, b),) = both(load_scenario("default"), mf)
    assert a.status == "error" and "fmi2SetReal returned Error" in a.message
    assert_same(a, b)


def test_controller_fmu_runs_natively_with_the_same_numbers() -> None:
    """``--controller fmu``: the StatePIController FMU stepped through its FMI calls from C
    (tracking anti-windup and the force-limited command included)."""
    for name in ("default", "saturation"):
        sc = load_scenario(name)
        out = {}
        for loop in ("python", "native"):
            with fmu_plan(prepare(sc), "fmu") as plan:
                assert all(type(b.block).__name__ == "FmuBlock" for b in plan.runs)
                out[loop] = [run_built(sc, b, fmu=plan.fmu, record=False, loop=loop)
                             for b in plan.runs]
        for a, b in zip(out["python"], out["native"], strict=True):
            assert_same(a, b)


@pytest.mark.parametrize("delay", [1, 3])
def test_delay_line(delay: int) -> None:
    sc = load_scenario("measured-output")
    res = {}
    for loop in ("python", "native"):
        built = prepare(sc).runs[0]
        res[loop] = simulate(built, delay=delay, loop=loop, stop_on_fall=False)
    assert_same(res["python"], res["native"])


def test_decimated_long_run_streams_the_same_metrics() -> None:
    """Past the exact bound the trace decimates; both loops feed it the same chunks."""
    sc = load_scenario("default")
    res = {}
    for loop in ("python", "native"):
        built = prepare(sc).runs[0]
        res[loop] = simulate(built, loop=loop, exact_samples=3000)
    a, b = res["python"], res["native"]
    assert a.streamed is not None and a.samples > len(a.t)
    assert_same(a, b)
    assert json.dumps(a.streamed, sort_keys=True) == json.dumps(b.streamed, sort_keys=True)


def _topics(path: Path) -> dict[str, Any]:
    s = open_session(path)
    out: dict[str, Any] = {}
    for key in ("plant", "measurement", "estimate", "controller", "disturbance"):
        try:
            td = s.topic(key)
        except Exception:
            continue
        out[key] = (td.t, td.data)
    out["events"] = [(e["t"], e["level"], e["name"], e["message"]) for e in s.events()]
    return out


@pytest.mark.parametrize(("scenario", "run"), [("default", 0), ("paper-fig6", 1)])
def test_recorded_session_has_the_same_messages(tmp_path: Path, scenario: str,
                                                run: int) -> None:
    """Every record of the session (ticks, disturbances, the end-stop and fell events) in
    the same order with the same values: the C loop stops at each event for the recorder."""
    sc = load_scenario(scenario)
    paths = {}
    for loop in ("python", "native"):
        built = prepare(sc).runs[run]
        res = run_built(sc, built, out_dir=tmp_path / loop, loop=loop)
        assert res.log_path is not None
        paths[loop] = res.log_path
    a, b = _topics(paths["python"]), _topics(paths["native"])
    assert a.keys() == b.keys()
    for key in a:
        if key == "events":
            assert a[key] == b[key]
        else:
            assert np.array_equal(a[key][0], b[key][0])
            assert a[key][1].tobytes() == b[key][1].tobytes(), key
    names = [e[2] for e in a["events"]]
    if scenario == "paper-fig6":  # viscous, short rail: end stop, then the fall
        assert names.index("end-stop") < names.index("fell")
    else:
        assert "disturbance" in names


def _sim_json(*argv: str) -> dict[str, Any]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main(["sim", "--json", "--no-log", "--no-plot", *argv]) == 0
    doc: dict[str, Any] = json.loads(out.getvalue())
    return doc


def test_cli_loop_option_gives_the_same_document() -> None:
    assert _sim_json("--scenario", "friction", "--loop", "python") == _sim_json(
        "--scenario", "friction", "--loop", "native") == _sim_json("--scenario", "friction")


def test_progress_is_reported_every_100_steps_alike() -> None:
    """progress(100) after every 100th step in both loops (a Ctrl-C raised from the
    progress bar stops both at the same step)."""
    calls: dict[str, list[int]] = {}
    for loop in ("python", "native"):
        built = prepare(load_scenario("paper-fig6")).runs[1]  # end stop, then the fall
        seen: list[int] = []
        simulate(built, loop=loop, progress=seen.append)
        calls[loop] = seen
    assert calls["native"] == calls["python"] and sum(calls["python"]) > 0


def test_sweep_rows_are_the_same_with_either_loop() -> None:
    """The sweep worker's runs (reused FMU instance, cached designs, delay, noise)."""
    from pendhil.sweep.sampling import rows
    from pendhil.sweep.spec import sweep_from_text
    from pendhil.sweep.worker import execute_row

    spec = sweep_from_text(TINY_SWEEP, name="tiny")
    for row in rows(spec):
        (_, a), (_, b) = (execute_row(spec, row, loop=loop) for loop in ("python", "native"))
        assert_same(a, b)


def test_without_the_library_the_python_loop_runs(monkeypatch: pytest.MonkeyPatch,
                                                  caplog: pytest.LogCaptureFixture) -> None:
    """A machine with neither a packaged library nor a compiler: a warning, the same run."""
    from pendhil.cosim import native

    def missing() -> None:
        raise native.NativeLoopError("cmake not found on PATH")

    built = prepare(load_scenario("friction")).runs[0]
    ref = simulate(built, loop="native")
    monkeypatch.setattr(native, "library", missing)
    with caplog.at_level("WARNING"):
        got = simulate(prepare(load_scenario("friction")).runs[0], loop="native")
    assert "native loop is unavailable" in caplog.text
    assert_same(ref, got)
