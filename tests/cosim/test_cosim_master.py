"""The co-simulation master: timing against the linear discrete closed loop, recording,
clean stop on an FMU failure, and a missing FMU variable reported before the run."""

from __future__ import annotations

import tomllib
import zipfile

import numpy as np
import pytest
from mcap.reader import make_reader

from pendhil.control import discretize
from pendhil.cosim import master
from pendhil.cosim.plant import FmuPlant
from pendhil.cosim.session import simulate
from pendhil.fmu import FmuError, fmu_path
from pendhil.loop import FLAG_SATURATED
from pendhil.plant import linear_model
from pendhil.scenario import ScenarioError, build_controller, build_run, parse_scenario

SMALL = """
duration = 1.0
ts = 0.001
[plant]
friction = "viscous"
stroke = 10.0
[initial]
x0 = [0.0, 0.0, 0.0005, 0.0, 0.0, 0.0]
[controller]
poles = ["-3+2j", "-3-2j", "-1+1.5j", "-1-1.5j", -5, -5, -20]
member = "integrate:0"
u_limit = "valve"
[[disturbances]]
kind = "torque"
t = 0.5
duration = 0.05
amplitude = 0.0002
"""


def _scenario(text=SMALL, name="small"):
    return parse_scenario(tomllib.loads(text), name=name)


def test_master_equals_linear_discrete_closed_loop_for_small_angles():
    """Viscous friction, tiny angle, no limit active: the FMU loop must equal the
    hand-built ZOH closed loop [x; w]_{k+1} = M [x; w]_k + G τ_k with the same gains."""
    sc = _scenario()
    run = sc.runs[0]
    res = simulate(build_run(sc, run))
    assert res.status == "ok" and len(res.t) == sc.steps + 1
    Kp, KI = np.array(res.gains["Kp"]), np.array(res.gains["KI"])
    A, B, _ = linear_model(run.plant)
    p = run.plant
    den = 4 * p.m_s + p.m_p
    G = np.zeros((6, 1))
    G[1, 0] = -3.0 / (p.L * den)
    G[3, 0] = 3.0 * (p.m_s + p.m_p) / (p.m_p * p.L**2 * den)
    Ad, BG = discretize(A, np.hstack([B, G]), sc.ts)
    Bd, Gd = BG[:, :1], BG[:, 1]
    x = np.array(run.x0)
    w = 0.0
    X = []
    for k in range(sc.steps + 1):
        X.append(x)
        u = Kp @ x + w
        tau = 0.0002 if 500 <= k < 550 else 0.0
        w = w + sc.ts * KI @ x
        x = Ad @ x + Bd[:, 0] * u + Gd * tau
    X = np.array(X)
    scale = np.max(np.abs(X), axis=0)
    assert np.all(np.max(np.abs(res.X - X), axis=0) <= 0.02 * scale + 1e-12)
    assert not np.any(res.flags & FLAG_SATURATED)
    # the torque pulse moved the pendulum (the disturbance reached the FMU)
    assert np.max(np.abs(res.X[500:700, 2] - res.X[500, 2])) > 3e-5


def test_run_scenario_records_a_session(tmp_path):
    sc = _scenario()
    (res,) = master.run_scenario(sc, out_dir=tmp_path)
    assert res.log_path is not None and res.log_path.suffix == ".mcap"
    assert res.log_path.parent == tmp_path
    counts: dict[str, int] = {}
    with open(res.log_path, "rb") as f:
        reader = make_reader(f)
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        attachments = [a.name for a in reader.iter_attachments()]
    n = sc.steps + 1
    assert counts["/plant/state"] == n and counts["/controller"] == n
    assert counts["/measurement"] == n
    # stored as steps (pendhil.log.record.steps): the start value, at each of the two changes the
    # value that held until then and the new one, and the last value again at the end
    assert counts["/disturbance"] == 1 + 2 * 2 + 1
    assert "scenario.toml" in attachments
    assert res.metrics["balanced"] is True
    assert res.metrics["max_abs_u"] == pytest.approx(np.max(np.abs(res.u)))
    # the loop's one record per tick carries the run's exact values
    from pendhil.log import open_session

    s = open_session(res.log_path)
    p = s.topic("plant")
    assert np.array_equal(np.column_stack([p[f] for f in p.fields[1:]]), res.outputs)
    assert np.array_equal(p["t"], res.t)
    c = s.topic("controller")
    assert np.array_equal(c["u_applied"], res.u) and np.array_equal(c["w"], res.w)
    assert np.array_equal(s.topic("measurement")["theta"], res.X[:, 2])


def test_fmu_failure_mid_run_stops_cleanly_and_keeps_the_record(tmp_path, monkeypatch):
    real_step = FmuPlant.step

    def failing_step(self, dt):
        if self.steps == 300:
            self.failed = True
            raise FmuError("fmi2DoStep returned Error at t = 0.300000 s: injected")
        real_step(self, dt)

    monkeypatch.setattr(FmuPlant, "step", failing_step)
    sc = _scenario()
    # the Python loop steps through FmuPlant.step (the native loop: test_native_loop.py)
    (res,) = master.run_scenario(sc, out_dir=tmp_path, loop="python")
    assert res.status == "error" and "injected" in res.message
    assert len(res.t) == 301 and np.all(np.isfinite(res.X))
    assert res.log_path is not None and res.log_path.exists()
    with open(res.log_path, "rb") as f:
        reader = make_reader(f)
        n_plant = sum(1 for _, ch, _ in reader.iter_messages(topics=["/plant/state"]))
    assert n_plant == 301


def test_missing_fmu_variable_is_named_before_the_run(tmp_path):
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmu_path()) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="F_fr"', b'name="friction_force"')
            dst.writestr(item, data)
    sc = _scenario()
    with pytest.raises(FmuError, match="scenario 'small'.*no variable 'F_fr'"):
        master.run_scenario(sc, out_dir=tmp_path, fmu=broken)
    assert list(tmp_path.glob("*.mcap*")) == []  # nothing started


def test_estimator_run_reconstructs_the_state():
    text = SMALL.replace('[controller]', '[estimator]\ntype = "kalman"\n[sensors]\n'
                         'resolution = [1e-5, 3.835e-4, 0.0621]\nnoise = [0, 0, 0.3]\n'
                         '[controller]').replace("0.0005, 0.0", "0.01, 0.0")
    sc = _scenario(text)
    res = simulate(build_run(sc, sc.runs[0]))
    assert res.status == "ok" and res.xhat is not None
    err = np.abs(res.xhat[200:] - res.X[200:])
    assert np.max(err[:, 2]) < 1e-3 and np.max(err[:, 0]) < 1e-4
    assert res.metrics == {}  # metrics are added by run_scenario
    assert master.run_metrics(build_run(sc, sc.runs[0]), res)["balanced"] is True


def test_paper_fig6_falls_for_each_cause_alone():
    """Why the paper's design falls on the nonlinear FMU, one cause per run: with Stribeck
    friction the pendulum passes THETA_FALL (0.5 rad) before the slider reaches the end
    stop (stick-slip alone is enough, also on a ±10 m rail); with viscous friction on the
    real ±0.25 m stroke it falls because the slider hits the end stop (the paper's poles
    need metres of travel); with viscous friction on a ±10 m rail it balances."""
    from pendhil.loop import THETA_FALL
    from pendhil.scenario import load_scenario

    sc = load_scenario("paper-fig6")
    runs = {r.label: r for r in sc.runs}
    out = {}
    for label, run in runs.items():
        res = simulate(build_run(sc, run))
        m = master.run_metrics(build_run(sc, run), res)
        at_stop = np.flatnonzero(np.abs(res.X[:, 0]) >= run.plant.stroke - 1e-6)
        out[label] = (res, m, float(res.t[at_stop[0]]) if len(at_stop) else None)
    for label in ("nonlinear FMU", "Stribeck, long rail"):
        res, m, t_stop = out[label]
        assert res.status == "fell" and t_stop is None  # fell, end stop never reached
        k = int(np.argmax(np.abs(res.X[:, 2]) > THETA_FALL))
        assert m["fell_at"] == pytest.approx(res.t[k])
        assert np.max(np.abs(res.X[:, 0])) < 0.25
    res, m, t_stop = out["viscous, short rail"]
    assert res.status == "fell" and t_stop is not None
    assert m["fell_at"] == pytest.approx(t_stop)  # the end stop is the fall
    assert f"end stop at t = {t_stop:.3f} s" in res.message
    res, m, _ = out["viscous, long rail"]
    assert res.status == "ok" and m["balanced"] and np.max(np.abs(res.X[:, 0])) > 1.0


def test_bad_run_override_is_reported_before_any_run(tmp_path):
    text = SMALL + """
[[runs]]
label = "good"
[[runs]]
label = "bad"
controller = { poles = [-1, -2] }
"""
    sc = _scenario(text)
    with pytest.raises(ScenarioError, match="run 'bad'.*2 closed-loop poles"):
        master.run_scenario(sc, out_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []  # no session of the good run was written


def test_end_record_says_balanced_or_fell(tmp_path):
    from pendhil.log import open_session

    good = master.run_scenario(_scenario(), out_dir=tmp_path / "a")[0]
    end = open_session(good.log_path).meta("end", "counts")
    assert end["balanced"] is True and end["fell_at"] is None and end["status"] == "ok"
    falling = SMALL.replace('friction = "viscous"\nstroke = 10.0',
                            'friction = "viscous"').replace("0.0005, 0.0", "0.2, 0.0")
    bad = master.run_scenario(_scenario(falling), out_dir=tmp_path / "b")[0]
    end = open_session(bad.log_path).meta("end", "counts")
    assert end["balanced"] is False and end["status"] == "fell"
    assert end["fell_at"] == pytest.approx(bad.metrics["fell_at"])


def test_default_runs_on_wire_sensors_with_a_smooth_valve_and_stroke_margin():
    """The main job (also what `pendhil hil` runs): measured, wire-quantised y through the
    Kalman filter; the valve command carries only mV of quantisation noise, the cart well
    inside the ±0.25 m stroke, and the torque pulse at 4 s is rejected."""
    from pendhil.scenario import load_scenario

    sc = load_scenario("default")
    run = sc.runs[0]
    assert run.sensors.wire and run.estimator.type == "kalman"
    res = simulate(build_run(sc, run))
    m = master.run_metrics(build_run(sc, run), res)
    assert res.xhat is not None and m["balanced"]
    assert m["max_abs_x"] < 0.15
    assert m["rms_du"] < 0.02 and m["max_abs_du"] < 0.1  # V per 1 ms step
    assert m["time_saturated"] == 0.0
    kick = (res.t > 4.0) & (res.t < 5.0)
    assert np.max(np.abs(res.X[kick, 2])) > 1e-3  # the pulse is felt …
    assert np.max(np.abs(res.X[res.t > 7.5, 2])) < 1e-3  # … and rejected


def test_saturation_scenario_shows_that_the_force_limited_loop_cannot_recover():
    """With the paper's member (a substantial KI) from 0.05 rad the command runs into the
    force limit; the plant limits the acting force F + T_D·Ḟ to A_p(p_s − p_0), so no
    anti-windup mode rescues the loop: each sits at the limit for a long stretch and falls
    (tracking, limited at the valve range, is never clamped). From 0.04 rad the command
    never reaches the limit and every mode balances alike."""
    import dataclasses

    from pendhil.scenario import load_scenario

    sc = load_scenario("saturation")
    runs = {r.label: r for r in sc.runs}
    assert max(abs(v) for v in build_controller(runs["none"], sc.ts)[1]["KI"]) > 100
    for label in ("none", "clamping", "back-calculation"):
        built = build_run(sc, runs[label])
        m = master.run_metrics(built, simulate(built))
        assert not m["balanced"] and m["fell_at"] is not None and m["fell_at"] < 1.5
        assert m["time_saturated"] > 0.3
    small = dataclasses.replace(runs["clamping"], x0=(0.0, 0.0, 0.04, 0.0, 0.0, 0.0))
    built = build_run(sc, small)
    m = master.run_metrics(built, simulate(built))
    assert m["balanced"] and m["time_saturated"] == 0.0


def test_friction_scenario_reports_limit_cycles_not_a_residual():
    """Stick-slip: both loops limit-cycle about x = 0; the amplitudes are reported and the
    residual (mean over whole periods) is tiny for both, whatever the phase at the end."""
    from pendhil.scenario import load_scenario

    sc = load_scenario("friction")
    m = {}
    for run in sc.runs:
        res = simulate(build_run(sc, run))
        m[run.label] = master.run_metrics(build_run(sc, run), res)
        assert m[run.label]["limit_cycle"] is True
        assert abs(m[run.label]["residual_x"]) < 1e-3
        assert m[run.label]["x_amplitude"] > 0.01
    assert m["ackermann"]["x_amplitude"] > 1.5 * m["state-pi"]["x_amplitude"]


def test_measured_output_estimators_on_wire_sensors():
    """Both estimators balance the loop on wire-quantised y and track the true state;
    the paper's member (high gains) does not survive the torque pulse."""
    from pendhil.scenario import load_scenario

    sc = load_scenario("measured-output")
    runs = {r.label: r for r in sc.runs}
    for label in ("kalman", "luenberger"):
        run = runs[label]
        assert run.sensors.wire
        res = simulate(build_run(sc, run))
        m = master.run_metrics(build_run(sc, run), res)
        assert m["balanced"] and m["rms_du"] < 0.02
        assert res.xhat is not None
        err = np.abs(res.xhat[500:] - res.X[500:])
        assert np.max(err[:, 0]) < 1e-3 and np.max(err[:, 2]) < 2e-3
    res = simulate(build_run(sc, runs["kalman, paper member"]))
    assert res.status == "fell"
    # quantised AND noisy sensors: the Kalman filter still balances the loop
    noisy = runs["kalman, noisy sensors"]
    assert not noisy.sensors.wire and all(v > 0 for v in noisy.sensors.noise)
    res = simulate(build_run(sc, noisy))
    assert master.run_metrics(build_run(sc, noisy), res)["balanced"]
    assert res.xhat is not None
    err = np.abs(res.xhat[500:] - res.X[500:])  # measured: 36 µm, 0.63 mrad
    assert np.max(err[:, 0]) < 2e-4 and np.max(err[:, 2]) < 3e-3
