"""``pendhil export controller``: the exported FMU is the scenario's designed block (the same
block ``pendhil sim`` builds, stepped side by side bit for bit) with the design recorded,
and it validates. The oracle is cosim.master.build_controller's block."""

from __future__ import annotations

import json
import random
import struct
import zipfile

import fmpy
import pytest
from fmpy.validation import validate_fmu

from helpers.cli import run_cli
from pendhil.export.controller import ExportError, design_of, write_controller_fmu
from pendhil.export.fmu_block import ControllerFmu
from pendhil.scenario import build_controller, load_scenario

SCALE = (0.1, 0.4, 0.05, 0.5, 60.0, 2000.0)


def _bits(v: float) -> bytes:
    return struct.pack("<d", v)


@pytest.mark.parametrize(("scenario", "label"), [
    ("default", None),
    ("saturation", "tracking"),
    ("saturation", "back-calculation"),
    ("paper-fig7", "viscous, long rail"),  # a state-P block: Kp = -K, KI = 0
])
def test_exported_fmu_is_the_scenario_block_without_setting_anything(tmp_path, scenario, label):
    path = write_controller_fmu(design_of(scenario, label), tmp_path)
    assert validate_fmu(str(path)) == []
    sc = load_scenario(scenario)
    run = next(r for r in sc.runs if label is None or r.label == label)
    block, info = build_controller(run, sc.ts)
    rng = random.Random(scenario)
    tracking = getattr(block, "antiwindup", "none") == "tracking"
    with ControllerFmu(path) as fmu:  # start values only: from resources/start_values.txt
        assert fmu.ts == sc.ts
        for k in range(3000):
            gain = 10.0 ** rng.uniform(-2.0, 0.5)
            x = [rng.gauss(0.0, s) * gain for s in SCALE]
            ua = max(-2.0, min(2.0, block.u))
            if tracking and k > 0:
                block.track(ua)
            u = block.step(x)
            got = fmu.period(x, u_applied=ua, track=tracking and k > 0)
            # u equal as numbers (a state-P block's p + 0.0 turns -0.0 into 0.0), w and
            # u_req as bit patterns for state-PI
            assert got == u, k
            assert fmu.flags == block.flags, k
            if info["type"] == "state-pi":
                assert (_bits(fmu.u_req), _bits(fmu.w)) == (_bits(block.u_req), _bits(block.w))


def test_the_design_is_recorded_in_the_model_description(tmp_path):
    path = write_controller_fmu(design_of("default", None), tmp_path / "c.fmu")
    md = fmpy.read_model_description(str(path))
    assert "poles" in md.description and "member" in md.description
    assert "PendulumParams(" in md.description and "scenario 'default'" in md.description
    with zipfile.ZipFile(path) as z:
        record = json.loads(z.read("documentation/design.json"))
        lines = z.read("resources/start_values.txt").decode().splitlines()
    assert record["scenario"] == "default" and record["member"]
    start = {v.name: v.start for v in md.modelVariables if v.start is not None}
    for i, kp in enumerate(record["Kp"]):
        assert float(start[f"Kp[{i + 1}]"]) == kp  # %.17g: the same double
        assert f"R {20 + i} {kp:.17g} Kp[{i + 1}]" in lines  # config.h: vr_Kp1 = 20


def test_unknown_run_names_the_runs():
    with pytest.raises(ExportError, match="no run 'nope'.*runs: none, clamping"):
        design_of("saturation", "nope")


def test_cli_writes_the_fmu_and_reports_errors(tmp_path):
    cmd = ["export", "controller", "--scenario", "saturation", "--run", "clamping",
           "--out", str(tmp_path), "--json"]
    out = run_cli(*cmd, check=True).stdout
    doc = json.loads(out)
    assert (tmp_path / "StatePIController.fmu").is_file() and doc["run"] == "clamping"
    bad = run_cli(*cmd[:4], "--run", "nope")
    assert bad.returncode == 2 and "pendhil: error:" in bad.stderr and "no run" in bad.stderr


def test_fmi3_export_is_the_fmi2_export(tmp_path):
    """``export controller --fmi 3``: valid against the FMI 3.0 and buildDescription XSDs,
    the same start values (XML and resources/start_values.txt) and the same outputs as the
    FMI 2.0 export over a run (which is the Python block bit for bit, above)."""
    import numpy as np
    from official_schemas import assert_fmu_file_valid

    cmd = ["export", "controller", "--scenario", "saturation", "--run", "back-calculation",
           "--json"]
    for fmi in (2, 3):
        out = run_cli(*cmd, "--fmi", str(fmi), "--out", str(tmp_path / f"c{fmi}.fmu"),
                      check=True).stdout
        assert json.loads(out)["fmi"] == fmi
    c2, c3 = tmp_path / "c2.fmu", tmp_path / "c3.fmu"
    assert assert_fmu_file_valid(c3) == "3.0" and assert_fmu_file_valid(c2) == "2.0"
    s2, s3 = ({v.name: v.start for v in fmpy.read_model_description(str(c)).modelVariables
               if v.start is not None} for c in (c2, c3))
    assert {k: s3[k] for k in s2} == s2
    with zipfile.ZipFile(c2) as z2, zipfile.ZipFile(c3) as z3:
        assert z2.read("resources/start_values.txt") == z3.read("resources/start_values.txt")
    rng = random.Random(5)
    t = np.arange(0.0, 1.0, 1e-3)
    names = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")
    rows = [(tk, *(rng.gauss(0.0, s) for s in SCALE)) for tk in t]
    x = np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])
    kw = {"stop_time": 1.0, "output_interval": 1e-3, "input": x,
          "output": ["u", "u_req", "w", "flags"]}
    r2, r3 = fmpy.simulate_fmu(str(c2), **kw), fmpy.simulate_fmu(str(c3), **kw)
    for name in kw["output"]:
        assert np.array_equal(r2[name], r3[name]), name
    assert np.ptp(r2["u"]) > 1.0 and np.any(r2["flags"] & 1)  # moving, saturating
