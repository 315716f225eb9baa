"""The HIL loop over the bus: lock-step against the direct co-simulation, every fault
class, the rig's own timeout, the CLI and its log, a short real-time run.

Lock-step is deterministic, so the assertions are exact about what happened (classes,
events, cycles); nothing here asserts timing (that is ``benchmarks/hil_timing.py``).
"""

from __future__ import annotations

import io
import json
import math
import re
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from helpers.cli import run_cli
from pendhil import cli
from pendhil.can.contract import STATE_FAULT, STATE_SAFE, load_contract
from pendhil.can.contract import wire_resolution as _wire_resolution
from pendhil.can.profiles import socketcan_unavailable
from pendhil.can.secoc import CommandSigner, load_key, published_key_file
from pendhil.hil.runner import LinkConfig, RunnerTiming
from pendhil.hil.session import SessionConfig, run_session
from pendhil.hil.spec import parse_fault
from pendhil.hil.watchdog import WatchdogConfig
from pendhil.plant import PendulumParams

KEY = load_key(published_key_file())


def wire_resolution(p=None):
    """The wire's steps of y = [x, θ, F] for plant parameters p (default: nominal)."""
    return _wire_resolution((p or PendulumParams()).A_p)

TS = 1e-3
C = load_contract()

@pytest.fixture(scope="module")
def scenario(hil_scenario_file) -> Path:
    """The HIL test scenario (tests/helpers/scenarios.py), 2 s, wire-quantised sensors."""
    return hil_scenario_file("hil-test", duration=2.0)


@pytest.fixture(params=[pytest.param("virtual", id="virtual"),
                        pytest.param("vcan0", id="socketcan-vcan0", marks=pytest.mark.vcan)])
def profile(request):
    """The bus profile the loop and the virtual rig run on."""
    if request.param == "vcan0":
        reason = socketcan_unavailable()
        if reason:
            pytest.skip(f"socketcan on vcan0 unavailable: {reason}")
    return request.param


def _run(scenario, **kw):
    kw.setdefault("lockstep", True)
    kw.setdefault("record", False)
    result, path = run_session(SessionConfig(scenario=scenario, **kw))
    return result, path


# ---- closed loop over the bus ------------------------------------------------------------
def test_lockstep_balances_and_matches_the_direct_cosimulation(scenario, profile):
    from pendhil.cosim.session import simulate
    from pendhil.scenario import build_run, load_scenario

    res, _ = _run(scenario, profile=profile)
    assert res.balanced, res.extra["metrics"]
    assert res.safety_events == [] and res.safe_state_reached_s is None
    n = res.extra["cycles"]
    assert res.frames["ok"] == n * 2 + n // 10  # encoder + pressure each cycle, status /10
    assert sum(v for k, v in res.frames.items() if k != "ok") == 0

    sc = load_scenario(scenario)
    direct = simulate(build_run(sc, sc.runs[0]), stop_on_fall=False)
    assert direct.status == "ok"
    h = res.history
    k = min(len(direct.t), len(h["t"]))
    np.testing.assert_allclose(h["t"][:k], direct.t[:k], atol=1e-12)
    # Same plant, controller, estimator and sensor resolutions; what differs is the force
    # (two 20 Pa-quantised pressures on the bus, one quantiser in the co-simulation) and
    # the valve voltage's 200 µV step. Measured: max |Δθ| 0.19 mrad, max |Δx| 2.1 mm
    # (RMS Δθ 0.05 mrad) over a response of 5 mrad and 95 mm. Tolerance: 0.5 mrad, 5 mm.
    dtheta = np.abs(h["X"][:k, 2] - direct.X[:k, 2]).max()
    dx = np.abs(h["X"][:k, 0] - direct.X[:k, 0]).max()
    assert dtheta < 5e-4, dtheta
    assert dx < 5e-3, dx
    assert np.abs(direct.X[:k, 2]).max() > 5 * dtheta  # the comparison is not vacuous


def test_controller_death_rig_times_out_to_neutral(scenario, profile):
    res, _ = _run(scenario, duration=1.2, kill_controller_at=1.0, profile=profile)
    rig = res.extra["rig"]
    assert "CmdTimeout" in rig["faults"] and rig["state"] == STATE_FAULT
    assert rig["valve_applied"] == 5.0  # neutral
    # the last command came in the cycle before t = 1 s; the rig's own 20 ms timeout
    # (drivers/README.md) fired in the first rig cycle beyond it
    waited = rig["cmd_timeout_s"] - rig["last_command_s"]
    assert 0.020 < waited <= 0.020 + 1.5 * TS


def _rig_on_a_bus():
    """A VirtualRig (viscous FMU at rest) and the controller's end of its virtual bus."""
    import can

    from pendhil.can.virtual_rig import VirtualRig
    from pendhil.cosim.plant import FmuPlant
    from pendhil.plant import PendulumParams

    p = PendulumParams(friction="viscous")
    name = f"rigtest-{id(p)}"
    ctrl = can.Bus(interface="virtual", channel=name)
    node = can.Bus(interface="virtual", channel=name)
    rig = VirtualRig(node, FmuPlant(p), params=p, key=KEY)
    ctrl.send(can.Message(arbitration_id=C.sync.frame_id, data=_SIGNER.sync(0),
                          is_extended_id=False))
    return rig, ctrl, node


_SIGNER = CommandSigner(KEY, C.valve, C.sync)


def _command(ctrl, counter, volts=5.1):
    import can

    data = _SIGNER.sign(C.valve.pack_values(counter & 0x0F, 1, 0, volts, 0))
    ctrl.send(can.Message(arbitration_id=C.valve.frame_id, data=data, is_extended_id=False))


def test_rig_timeout_counts_its_own_cycles_not_a_stall_of_its_thread():
    # The virtual node's thread is descheduled for 8 ms while the controller keeps sending:
    # the 8 commands wait in the node's queue, and the node's next cycle catches the plant
    # up 9 periods (what the real-time thread does). The controller never went silent, so
    # no CmdTimeout. Then the whole process stalls 25 ms (nothing sent, nothing run): the
    # node catches up 25 periods in one cycle; a wall-time rule (rig time − last command
    # > 20 ms) would latch CmdTimeout at its next cycle. Then the controller really stops:
    # 20 node cycles pass, the 21st latches CmdTimeout and the valve goes neutral.
    from pendhil.can.contract import STATE_ACTIVE

    rig, ctrl, node = _rig_on_a_bus()
    try:
        rig.begin()
        k = 0
        for _ in range(5):
            _command(ctrl, k)
            k += 1
            rig.step()
        for _ in range(8):  # the node's thread stalls: commands queue up
            _command(ctrl, k)
            k += 1
        rig.step(periods=9)  # wakes, takes the queue, catches the plant up
        assert rig.state == STATE_ACTIVE and rig.valve == pytest.approx(5.1)
        # both threads stalled (host descheduled the process) for 25 ms: no commands
        # queued, the node catches up 25 periods in one cycle, then the controller is back
        rig.step(periods=25)
        _command(ctrl, k)
        k += 1
        rig.step()
        assert "CmdTimeout" not in rig.latched and rig.state == STATE_ACTIVE
        # now the controller is dead: the node runs its cycles and counts them
        for n in range(1, 22):
            rig.step()
            assert ("CmdTimeout" in rig.latched) == (n > 20), n
        assert rig.state == STATE_FAULT and rig.valve == 5.0
    finally:
        rig.plant.close()
        ctrl.shutdown()
        node.shutdown()


#: fault → the frame class (or link counter) that shows it → the watchdog reason (None:
#: tolerated, the loop stays balanced). The fault starts at 0.5 s.
FAULT_CASES = [
    ("drop:encoder@0.5,p=0.6", "wrong_sequence", "stale"),
    ("burst:encoder@0.5,n=5", "wrong_sequence", "stale"),
    ("delay:encoder@0.5,d=0.0025", "late", "stale"),
    ("duplicate:encoder@0.5", "repeated", None),
    ("reorder:pressure@0.5", "out_of_order", None),
    ("delay:pressure@0.5,d=0.0025", "late", "stale"),
    ("corrupt:pressure@0.5", "crc_error", "stale"),
    ("dlc:encoder@0.5", "wrong_length", "stale"),
    ("stuck-counter:encoder@0.5", "repeated", "stale"),
    ("flood@0.5-0.7,n=8", "unknown_id", None),
    ("silence@0.5", None, "stale"),
    ("silence:status@0.5", None, "status-timeout"),
    ("send-error@0.5", "send_errors", "send-error"),
    ("corrupt:valve@0.5", "rig:crc_error", "rig-fault"),
    ("silence:valve@0.5", "rig:CmdTimeout", "rig-fault"),
]


@pytest.mark.parametrize("spec, shows, reason", FAULT_CASES, ids=[c[0] for c in FAULT_CASES])
def test_every_fault_class_is_detected(scenario, profile, spec, shows, reason):
    fault = parse_fault(spec)
    res, _ = _run(scenario, duration=0.8, faults=[fault], profile=profile)
    link = res.extra["link"]
    rig = res.extra["rig"]
    if shows is None:
        pass
    elif shows.startswith("rig:"):
        what = shows[4:]
        assert what in rig["faults"] or rig["cmd_frames"].get(what.lower(), 0) > 0, rig
    elif shows in res.frames:
        assert res.frames[shows] > 0, res.frames
    else:
        assert link[shows] > 0, link
    hits = res.extra["faults"][0]["hits"]
    assert hits > 0
    if reason is None:
        assert res.safety_events == [], res.safety_events
        assert res.balanced
        return
    assert [e["reason"] for e in res.safety_events] == [reason]
    ev = res.safety_events[0]
    assert ev["t"] >= fault.start
    t_safe = res.safe_state_reached_s
    assert t_safe is not None and t_safe >= ev["t"]
    if reason == "stale":  # safe state within 3 cycles of the loss of valid data
        assert t_safe - res.extra["invalid_since_s"] <= 3 * TS + 1e-9
    # it stays safe: SAFE frames to the end, the rig holds the valve neutral
    assert rig["state"] in (STATE_SAFE, STATE_FAULT)
    assert rig["valve_applied"] == 5.0
    assert not res.balanced


def test_reordered_frames_are_late_not_lost(scenario):
    # every pair of pressure frames swapped for 0.2 s: each pair is one counter jump and one
    # late frame; the E2E window counts nothing lost (profile 2 alone would count 1 per pair)
    res, _ = _run(scenario, duration=0.8, faults=[parse_fault("reorder:pressure@0.5-0.7")])
    n_pairs = res.extra["faults"][0]["hits"]
    assert n_pairs > 50
    assert res.frames["out_of_order"] == res.frames["wrong_sequence"] == n_pairs
    assert res.extra["link"]["lost"] == 0
    assert res.safety_events == []


def test_a_constant_pressure_delay_is_caught_by_pairing(scenario):
    # delayed from the first frame on: the pressure frame's own arrival times look steady
    # (the transit baseline absorbs a constant delay: nothing counts as late), but its
    # SampleTime is two cycles behind the encoder's of the same poll. Without the pairing
    # the data would be valid from cycle 2 on (the first pressure frame arrives then) and
    # this relaxed watchdog (10 cycles) would never trip.
    res, _ = _run(scenario, duration=0.3, faults=[parse_fault("delay:pressure@0,d=0.0015")],
                  watchdog=WatchdogConfig(stale_cycles=10))
    assert res.extra["link"]["late"] == 0
    assert [e["reason"] for e in res.safety_events] == ["stale"]
    assert res.safe_state_reached_s == pytest.approx(9 * TS)
    age = re.search(r"pressure sample ([0-9.]+) ms old", res.safety_events[0]["message"])
    assert age and 1.5 < float(age.group(1)) <= 2.0  # 2 ms, less up to one 256 µs quantum


def test_safe_state_is_not_left_by_itself(scenario):
    # a short burst: the data comes back after 5 frames, the loop must stay safe
    res, _ = _run(scenario, duration=1.0, faults=[parse_fault("burst:encoder@0.5,n=5")])
    assert len(res.safety_events) == 1
    assert res.extra["rig"]["state"] == STATE_SAFE
    u = res.history["u"]
    k_safe = int(round(res.safe_state_reached_s / TS))
    assert np.all(u[k_safe:] == 0.0)


def test_restart_is_explicit_and_clears_the_rig(scenario):
    from pendhil.can.faults import Fault
    from pendhil.can.profiles import load_profile
    from pendhil.control import Estimator
    from pendhil.cosim.plant import STATES, FmuPlant
    from pendhil.hil.runner import HilRunner
    from pendhil.loop import ControlLoop
    from pendhil.scenario import build_controller, load_scenario

    run = load_scenario(scenario).runs[0]
    block, _ = build_controller(run, TS)
    est = Estimator.kalman(run.plant, TS, resolution=wire_resolution(run.plant))
    runner = HilRunner(load_profile("virtual"), lambda rig: ControlLoop(rig, block, est),
                       link=LinkConfig(lockstep=True,
                                       faults=[Fault("silence", "valve", 0.5, 0.52)]),
                       params=run.plant,
                       make_plant=lambda: FmuPlant(run.plant, None,
                                                   dict(zip(STATES, run.x0, strict=True))))
    try:
        res = runner.run(0.6)  # commands lost for 20 ms: the rig times out and latches
        assert [e["reason"] for e in res.safety_events] == ["rig-fault"]
        assert res.extra["rig"]["faults"] == ["CmdTimeout"]
        res = runner.run(0.1)  # the fault window is over: nothing restarts by itself
        assert res.extra["rig"]["state"] == STATE_FAULT
        assert np.all(res.history["u"][-100:] == 0.0)
        runner.restart()
        res = runner.run(1.5)
        rig = res.extra["rig"]
        assert rig["faults"] == [] and rig["state"] == 2, (res.safety_events, rig)  # ACTIVE
        assert len(res.safety_events) == 1  # the watchdog is armed, nothing new tripped
        h = res.history
        assert len(h["t"]) == 2200 and h["t"][-1] == pytest.approx(2.199)
        assert np.any(h["u"][-1000:] != 0.0)
        assert np.abs(h["X"][-500:, 2]).max() < 0.01  # balancing again
    finally:
        runner.close()
        runner.vrig.plant.close()


def test_angle_limit_trips(scenario):
    # no feedback at all (K = 0): the pendulum falls and the angle limit ends the run
    bad = scenario.with_name("zero-gain.toml")
    bad.write_text(scenario.read_text().replace(
        'poles = [-6, -7, -8, -9, -25, -30]\n', "K = [0, 0, 0, 0, 0, 0]\n"))
    res, _ = _run(bad, duration=0.5, watchdog=WatchdogConfig(theta_limit=0.02))
    assert [e["reason"] for e in res.safety_events] == ["angle"]
    k = int(round(res.safety_events[0]["t"] / TS))
    assert abs(res.history["X"][k, 2]) > 0.02 > abs(res.history["X"][k - 2, 2])


def test_non_finite_estimate_trips():
    from pendhil.can.profiles import load_profile
    from pendhil.control import Estimator, StateP
    from pendhil.cosim.plant import FmuPlant
    from pendhil.design import ackermann
    from pendhil.hil.runner import HilRunner
    from pendhil.loop import ControlLoop
    from pendhil.plant import PendulumParams, linear_model

    p = PendulumParams(friction="viscous")
    A, B, _ = linear_model(p)
    K = ackermann(A, B, [-6, -7, -8, -9, -25, -30], ts=TS)
    kalman = Estimator.kalman(p, TS, resolution=wire_resolution(p))

    class Broken:  # an estimator that fails numerically at t = 0.2 s
        def update(self, m, u_prev):
            x = kalman.update(m, u_prev)
            return [math.nan] * 6 if m.t >= 0.2 else x

    def make_loop(rig):
        return ControlLoop(rig, StateP(K, TS, u_min=-2.6, u_max=2.6), Broken())

    runner = HilRunner(load_profile("virtual"), make_loop, link=LinkConfig(lockstep=True),
                       params=p,
                       make_plant=lambda: FmuPlant(p, start={"theta": 0.01}))
    try:
        res = runner.run(0.3)
    finally:
        runner.close()
        runner.vrig.plant.close()
    assert [e["reason"] for e in res.safety_events] == ["non-finite"]
    assert res.safe_state_reached_s == pytest.approx(0.2)  # the same cycle
    assert res.extra["rig"]["valve_applied"] == 5.0


def test_a_saturated_encoder_goes_stale_not_unnoticed():
    # A plant on a long rail (HilRunner directly: ``pendhil hil`` refuses such a run) with
    # no feedback, the slider running out at 1 m/s from 0.3 m: past the end of the DBC's
    # Position range (cantools) the rig sends the range's end. That is not a measurement:
    # the data goes invalid when the true x passes the last count but one, and the stale
    # watchdog trips 3 cycles on (the stroke watchdog, 5 mm inside the ±10 m end stops,
    # never could; the angle limit is out of the way here).
    import cantools

    from pendhil.can.profiles import load_profile
    from pendhil.control import StateP
    from pendhil.cosim.plant import FmuPlant
    from pendhil.hil.runner import HilRunner
    from pendhil.loop import ControlLoop
    from pendhil.plant import PendulumParams

    sig = cantools.database.load_file(str(C.path)).get_message_by_name(
        "Encoder").get_signal_by_name("Position")
    p = PendulumParams(friction="viscous", stroke=10.0)
    runner = HilRunner(load_profile("virtual"),
                       lambda rig: ControlLoop(rig, StateP(np.zeros(6), TS)),
                       link=LinkConfig(lockstep=True), params=p,
                       watchdog=WatchdogConfig(theta_limit=10.0),
                       make_plant=lambda: FmuPlant(p, start={"x": 0.3, "x_dot": 1.0}))
    try:
        res = runner.run(0.1)
    finally:
        runner.close()
        runner.vrig.plant.close()
    x = res.history["X"][:, 0]
    t_cross = res.history["t"][np.argmax(x > sig.maximum - 1.5 * sig.scale)]
    assert x.max() > sig.maximum + 0.005  # the slider went beyond the range
    assert [e["reason"] for e in res.safety_events] == ["stale"]
    assert "saturated" in res.safety_events[0]["message"]
    assert t_cross <= res.extra["invalid_since_s"] <= t_cross + TS
    assert res.safe_state_reached_s == pytest.approx(res.extra["invalid_since_s"] + 2 * TS)


# ---- CLI and log ---------------------------------------------------------------------
def _cli(argv):
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(argv)
    return rc, buf.getvalue()


def test_cli_fault_takes_several_specs_and_repeats(scenario):
    """`--fault SPEC ...` (the issue's form) and a repeated --fault both add faults."""
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.4", "--scenario", str(scenario),
                    "--no-log", "--json", "--fault", "duplicate:encoder@0.1-0.2",
                    "reorder:pressure@0.2-0.3", "--fault", "duplicate:status@0.1"])
    faults = [f["fault"] for f in json.loads(out)["faults"]]
    assert faults == ["duplicate:encoder@0.1-0.2", "reorder:pressure@0.2-0.3",
                      "duplicate:status@0.1-"]


def test_cli_json_keys_and_log(scenario, tmp_path):
    DecoderFactory = pytest.importorskip("mcap_ros2.decoder").DecoderFactory  # the oracle
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.7", "--scenario", str(scenario),
                    "--fault", "corrupt:pressure@0.5-0.6", "--out", str(tmp_path), "--json"])
    d = json.loads(out)
    assert rc == 1  # not balanced: the loop went to its safe state
    for key in ("balanced", "lateness_us", "latency_us", "overruns", "frames",
                "safety_events", "safe_state_reached_s"):
        assert key in d
    assert set(d["lateness_us"]) == {"p50", "p99", "max"}
    assert set(d["latency_us"]) == {"p50", "p99"}
    assert set(d["frames"]) == {"ok", "repeated", "wrong_sequence", "crc_error",
                                "wrong_length", "unknown_id", "out_of_order", "auth_error"}
    assert d["safety_events"][0]["reason"] == "stale"
    # the first corrupted pressure frame is the one polled at 0.5 s; the sample before it
    # is 1.0 ms old then (valid, max_age 1.5 ms), stale from 0.501 s; three stale cycles
    # → SAFE in the cycle at 0.503 s
    assert d["invalid_since_s"] == pytest.approx(0.501)
    assert d["safe_state_reached_s"] == pytest.approx(0.503)
    # the log, read with the mcap library: every frame with its class, the safety event
    path = Path(d["log"])
    assert path.suffix == ".mcap" and path.is_file()
    classes: dict[int, int] = {}
    tx_after = []
    events = []
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, msg in reader.iter_decoded_messages(
                topics=["/can/frames"]):
            if msg.rx:
                classes[msg.cls] = classes.get(msg.cls, 0) + 1
            elif msg.t > d["safe_state_reached_s"] - 1e-9:
                tx_after.append(bytes(msg.data[:msg.dlc]))
        f.seek(0)
        for _s, _c, message in make_reader(f).iter_messages(topics=["/events"]):
            events.append(json.loads(message.data))
    assert classes.get(3) == d["frames"]["crc_error"] > 0  # FrameClass.CRC_ERROR
    assert classes.get(0) == d["frames"]["ok"]
    # after the trip every valve frame is SAFE (Enable bit 4 of byte 1 clear, 5 V)
    assert tx_after and all(not (b[1] & 0x10) and b[2:4] == (25000).to_bytes(2, "little")
                            for b in tx_after)
    assert any(e["name"] == "safety.stale" for e in events)


def _metadata_and_attachments(path):
    """Every metadata record (values JSON-decoded where they are JSON) and attachment of
    an MCAP file, read with the mcap library."""
    meta, att = {}, {}
    with Path(path).open("rb") as f:
        reader = make_reader(f)
        for rec in reader.iter_metadata():
            d = {}
            for k, v in rec.metadata.items():
                try:
                    d[k] = json.loads(v)
                except ValueError:
                    d[k] = v
            meta[rec.name] = d
        for a in reader.iter_attachments():
            att[a.name] = a.data
    return meta, att


def test_hil_session_metadata_is_complete(tmp_path):
    # plant parameters, Ts, gains at full precision and the requested poles, the
    # estimator, the sensor resolutions on the wire, the bus profile, the scenario file
    import tomllib

    import cantools

    from pendhil.control import Estimator
    from pendhil.design import statepi_gains
    from pendhil.plant import PendulumParams, linear_model
    from pendhil.scenario import load_scenario

    rc, out = _cli(["hil", "--lockstep", "--duration", "0.2", "--out", str(tmp_path),
                    "--json"])
    d = json.loads(out)
    assert rc == 0 and d["balanced"]
    meta, att = _metadata_and_attachments(d["log"])
    src = (Path(__file__).parents[2] / "src/pendhil/scenario/scenarios/default.toml")
    toml = tomllib.loads(src.read_text())
    assert att["scenario.toml"] == src.read_bytes()
    assert att["pendulum.dbc"] == C.path.read_bytes()
    # the plant: every appendix parameter and option, as the scenario sets them
    plant = PendulumParams(**toml["plant"])
    for name, value in plant.as_dict().items():
        assert meta["plant"][name] == value, name
    # Ts, in the scenario record and on the bus (the DBC's cycle time, read by cantools)
    db = cantools.database.load_file(str(C.path))
    assert meta["scenario"]["ts"] == toml["ts"] == 0.001
    assert meta["hil"]["ts"] == db.get_message_by_name("ValveCmd").cycle_time / 1000
    # gains exactly as the design gives them (full precision: == on every float)
    A, B, _ = linear_model(plant)
    ctl = toml["controller"]
    poles = [complex(p) for p in ctl["poles"]]
    res = statepi_gains(A, B, np.array(poles), member=ctl["member"], ts=toml["ts"])
    g = meta["controller"]
    assert g["Kp"] == [float(v) for v in res.Kp] and g["KI"] == [float(v) for v in res.KI]
    assert [complex(*p) if isinstance(p, list) else complex(p) for p in g["poles"]] == poles
    # the sensors on the wire: the DBC's scales (cantools), F from two pressures
    enc, pres = db.get_message_by_name("Encoder"), db.get_message_by_name("Pressure")
    scale = {m.name + "." + s.name: s.scale for m in (enc, pres) for s in m.signals}
    wire = [scale["Encoder.Position"], scale["Encoder.Angle"],
            plant.A_p * scale["Pressure.PressureA"] * math.sqrt(2.0)]
    assert meta["sensors"]["model"] == "wire"
    assert meta["sensors"]["resolution"] == pytest.approx(wire, rel=1e-12)
    assert meta["sensors"]["pressure_pa_per_count"] == scale["Pressure.PressureA"]
    # the estimator: the Kalman filter for those resolutions, its gain M at full precision
    e = meta["estimator"]
    kal = Estimator.kalman(plant, 0.001, force_noise=toml["estimator"]["force_noise"],
                           torque_noise=toml["estimator"]["torque_noise"],
                           resolution=wire)
    assert e["type"] == "kalman" and e["resolution"] == pytest.approx(wire, rel=1e-12)
    np.testing.assert_allclose(np.array(e["M"]), kal.M, rtol=1e-9, atol=0)
    # the bus profile
    prof = tomllib.loads((Path(__file__).parents[2] / "drivers/profiles/virtual.toml")
                         .read_text())
    assert {k: meta["hil"][k] for k in ("profile", "interface", "bitrate", "mode")} == {
        "profile": prof["name"], "interface": prof["interface"], "bitrate": prof["bitrate"],
        "mode": "lockstep"}
    assert meta["scenario"]["name"] == load_scenario("default").name


def test_cli_run_label_picks_the_run_and_says_so(tmp_path):
    # the file is named <time>-hil-<scenario>[-<run>].mcap like pendhil sim's sessions
    # (logs/README.md), the label made a file name (", " → "_")
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.05", "--scenario",
                    "measured-output", "--run", "kalman, paper member", "--out",
                    str(tmp_path), "--json"])
    d = json.loads(out)
    assert d["run"] == "kalman, paper member"
    assert re.fullmatch(r"\d{8}-\d{6}-hil-measured-output-kalman_paper_member\.mcap",
                        Path(d["log"]).name), d["log"]
    meta, _ = _metadata_and_attachments(d["log"])
    assert meta["scenario"]["run"] == "kalman, paper member"
    assert meta["controller"]["member"] == "paper"
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.05", "--scenario",
                    "measured-output", "--no-log"])
    assert "run 'kalman' (1 of 5; --run LABEL picks another" in out
    # a single-run scenario: no run label in the name
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.05", "--out", str(tmp_path),
                    "--json"])
    assert re.fullmatch(r"\d{8}-\d{6}-hil-default\.mcap", Path(json.loads(out)["log"]).name)


@pytest.mark.parametrize("scenario_name, run, fits", [
    ("saturation", "clamping", []),
    ("paper-fig6", "viscous, long rail", ["nonlinear FMU", "viscous, short rail"]),
])
def test_cli_refuses_a_stroke_the_wire_cannot_encode(scenario_name, run, fits, tmp_path,
                                                     capsys):
    # the drivers/README example the audit ran (10 m stroke): the encoder's Position only
    # covers the DBC's range (read here with cantools), so the run is refused up front —
    # exit 2, no session file — with the run, its stroke, the range and what to do
    import cantools

    sig = cantools.database.load_file(str(C.path)).get_message_by_name(
        "Encoder").get_signal_by_name("Position")
    rc = cli.main(["hil", "--lockstep", "--scenario", scenario_name, "--run", run,
                   "--duration", "3", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("pendhil: error: ")
    for part in (f"run {run!r}", "±10 m stroke", f"{sig.minimum:g} … {sig.maximum:g} m",
                 f"stroke ≤ {min(-sig.minimum, sig.maximum):g} m", "pendhil sim",
                 *(repr(f) for f in fits)):
        assert part in err, (part, err)
    assert list(tmp_path.iterdir()) == []


def test_a_stroke_just_inside_the_wire_runs(scenario, tmp_path):
    # the limit is the DBC's range, not a number of the scenarios: 1 count beyond it is
    # refused, the range itself runs
    from pendhil.hil.session import HilError

    lo, hi = C.signal_range("encoder", "Position")
    reach = min(-lo, hi)
    for stroke, ok in ((reach + 1e-5, False), (reach, True)):
        sc = tmp_path / f"stroke-{ok}.toml"
        sc.write_text(scenario.read_text().replace('[plant]\n',
                                                   f"[plant]\nstroke = {stroke!r}\n"))
        if ok:
            res, _ = _run(sc, duration=0.05)
            assert res.extra["cycles"] == 50
        else:
            with pytest.raises(HilError, match="stroke"):
                _run(sc, duration=0.05)


@pytest.mark.parametrize("spec", ["silence@5", "silence@1", "drop:encoder@1-2,p=0.5"])
def test_cli_refuses_a_fault_that_starts_after_the_run(spec, tmp_path, capsys):
    rc = cli.main(["hil", "--lockstep", "--duration", "1", "--fault", spec, "--out",
                   str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert parse_fault(spec).describe() in err and "1 s run" in err, err
    assert list(tmp_path.iterdir()) == []  # refused before a session was started


def test_summary_names_the_rig_state_and_a_silent_heartbeat(scenario):
    # the state's name from the DBC's value table (read with cantools); a status silence
    # is reported as the missing heartbeat it is, not as something the rig said
    import cantools

    choices = cantools.database.load_file(str(C.path)).get_message_by_name(
        "RigStatus").get_signal_by_name("State").choices
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.1", "--scenario", str(scenario),
                    "--no-log"])
    assert rc == 0 and f"rig: state {choices[2]}," in out  # ACTIVE
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.6", "--scenario", str(scenario),
                    "--no-log", "--fault", "silence:status@0.5"])
    assert rc == 1 and f"rig: state {choices[STATE_SAFE]}," in out
    trip = next(line for line in out.splitlines() if "SAFETY" in line)
    assert "tripped by status-timeout" in trip and "rig reports" not in trip
    assert "no RigStatus frame" in trip and "timeout 35.0 ms" in trip, trip


def test_cli_unknown_run_label_names_the_runs(capsys):
    rc = cli.main(["hil", "--lockstep", "--scenario", "saturation", "--run", "nope",
                   "--no-log"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "no run 'nope'" in err and "'back-calculation'" in err


def test_help_lists_every_fault_key_the_parser_takes(capsys):
    from pendhil.can.faults import KEYS, KINDS

    with pytest.raises(SystemExit):
        cli.main(["hil", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for kind in KINDS:
        assert kind in text
        for fk in KEYS[kind]:
            assert f"{fk.key}={fk.meaning}" in text, (kind, fk.key)
            # and the parser takes that key for that kind (the same table)
            assert parse_fault(f"{kind}@1,{fk.key}=1").params == {fk.key: 1.0}
    assert "d=seconds late" in text and "p=probability" in text
    with pytest.raises(Exception, match="keys: d"):
        parse_fault("delay@1,ms=5")


def test_cli_check_bus_load(tmp_path):
    rc, out = _cli(["hil", "--check", "--json"])
    d = json.loads(out)
    assert rc == 0 and d["bitrate"] == 1_000_000

    def bits(n, worst):  # ISO 11898 frame length; stuffing bound of Davis et al. (2007)
        return 47 + 8 * n + ((34 + 8 * n - 1) // 4 if worst else 0)
    nominal = sum(bits(c.length, False) / c.cycle_time for c in C.frames.values()) / 1e6
    worst = sum(bits(c.length, True) / c.cycle_time for c in C.frames.values()) / 1e6
    assert d["load"] == pytest.approx(nominal) and d["load_worst"] == pytest.approx(worst)
    # the valve command is 8 bytes since it carries its MAC: 34.4 % / 41.9 %
    assert 0.34 < d["load"] < 0.35 and 0.41 < d["load_worst"] < 0.42
    slow = tmp_path / "slow.toml"
    slow.write_text('interface = "virtual"\nchannel = "x"\nbitrate = 500000\n')
    rc, out = _cli(["hil", "--check", "--profile", str(slow)])
    assert rc == 1 and "(EXCEEDS the 70 % guideline)" in out
    rc, out = _cli(["hil", "--check"])
    assert rc == 0 and "(within the 70 % guideline)" in out


@pytest.mark.parametrize("argv, fragment", [
    (["hil", "--profile", "nonesuch", "--check"], "no bus profile 'nonesuch'"),
    (["hil", "--fault", "explode@1", "--lockstep"], "unknown kind 'explode'"),
    (["hil", "--scenario", "nonesuch", "--lockstep", "--no-log"], "unknown scenario"),
])
def test_cli_errors_name_the_problem(argv, fragment, capsys):
    rc = cli.main(argv)
    assert rc == 2
    assert fragment in capsys.readouterr().err


def test_udp_multicast_profiles_are_refused(tmp_path):
    p = tmp_path / "udp.toml"
    p.write_text('interface = "udp_multicast"\nchannel = "239.0.0.1"\nbitrate = 1000000\n')
    rc = cli.main(["hil", "--check", "--profile", str(p)])
    assert rc == 2


# ---- real time -----------------------------------------------------------------------
def test_short_realtime_run_balances(scenario, profile):
    # Two seconds on the wall clock with the rig in its own thread. The machine is shared:
    # a stall of a few ms must not end the run here (timing is the benchmark's business),
    # so the stale limit is relaxed; the assertion is that the loop balances over the bus.
    # A run the runner attributes to a host stall (``host_stall`` on its safety event: a
    # loaded 2-core machine can stop the loop for several ms, long enough to lose the
    # pendulum) is repeated once and, if that stalls too, skipped with both reasons — the
    # rule of the fresh-process test below; a fall without a stall always fails.
    # On vcan0 the heartbeat may be late by more than the real host's 35 ms (the vcan
    # tier runs in an emulated VM, a frame round trip 3–5 ms and stalls far longer):
    # the status timeout is RunnerTiming's, relaxed like the stale limit.
    # The rig's own command timeout likewise (SessionConfig.cmd_timeout; 20 ms default).
    vm = profile == "vcan0"
    timing = RunnerTiming(status_timeout=0.5) if vm else RunnerTiming()
    stalls = []
    for _attempt in range(2):
        res, _ = _run(scenario, lockstep=False, duration=2.0, profile=profile, timing=timing,
                      cmd_timeout=0.5 if vm else 0.020,
                      watchdog=WatchdogConfig(stale_cycles=50, overrun_streak=50))
        assert res.extra["mode"] == "realtime"
        ev = res.safety_events[0] if res.safety_events else None
        if res.balanced or ev is None or not ev.get("host_stall"):
            assert res.balanced, (res.safety_events, res.extra["metrics"])
            assert res.frames["ok"] > 0.9 * 2 * res.extra["cycles"]
            return
        stalls.append(f"{ev['reason']} at {ev['t']:.3f} s: {ev['message']}")
    pytest.skip("a host stall in both attempts: " + " | ".join(stalls))


def test_realtime_latency_is_nan_without_a_fresh_sample():
    # 0.6 s on the wall clock; the encoder frames stop for 0.2 s (stale, watchdog relaxed):
    # the timing record of each cycle without fresh valid data carries latency NaN — never
    # the last latency repeated. No timing values are asserted.
    from pendhil.can.profiles import load_profile
    from pendhil.control import Estimator, StateP
    from pendhil.cosim.plant import FmuPlant
    from pendhil.design import ackermann
    from pendhil.hil.runner import HilRunner
    from pendhil.loop import ControlLoop
    from pendhil.plant import PendulumParams, linear_model

    class Rec:  # records the timing topic, ignores the rest
        def __init__(self):
            self.timing_rows = []

        def timing(self, t, lateness, cycle, latency, overrun):
            self.timing_rows.append((t, latency))

        def __getattr__(self, name):
            if name == "tick_writer":
                raise AttributeError(name)
            return lambda *a, **k: None

    p = PendulumParams(friction="viscous")
    A, B, _ = linear_model(p)
    K = ackermann(A, B, [-6, -7, -8, -9, -25, -30], ts=TS)
    est = Estimator.kalman(p, TS, resolution=wire_resolution(p))
    rec = Rec()
    runner = HilRunner(load_profile("virtual"),
                       lambda rig: ControlLoop(rig, StateP(K, TS, u_min=-2.6, u_max=2.6), est,
                                               rec),
                       link=LinkConfig(faults=[parse_fault("silence:encoder@0.2-0.4")]),
                       params=p, recorder=rec, timing=RunnerTiming(rt_priority=0),
                       watchdog=WatchdogConfig(stale_cycles=10_000, overrun_streak=10_000),
                       make_plant=lambda: FmuPlant(p, start={"theta": 0.002}))
    try:
        runner.run(0.6)
    finally:
        runner.close()
        runner.vrig.plant.close()
    inside = [lat for t, lat in rec.timing_rows if 0.203 <= t < 0.4]
    outside = [lat for t, lat in rec.timing_rows if t < 0.19 or t > 0.45]
    # how many cycles fall inside the silence depends on the host's load (a loaded host
    # skips deadlines): a few suffice, and every one of them must carry NaN
    assert len(inside) >= 3 and all(math.isnan(v) for v in inside)
    # fresh samples outside the silence give finite latencies (how many depends on how
    # busy the host is: a loaded machine leaves cycles without a fresh sample)
    finite = [v for v in outside if math.isfinite(v)]
    assert len(finite) >= 20 and len(set(finite)) > 10


#: Trips that are the right reaction to a host (or process) that could not keep 1 kHz —
#: the loop's own watchdog, the issue's rule; tolerated only when the runner found a stall.
HOST_STALL_TRIPS = ("stale", "overrun")
RT_SECONDS = 6.0
BALANCE_SECONDS = 5.0


def _hil_in_a_fresh_process(out: Path) -> tuple[dict, np.ndarray]:
    """``pendhil hil --duration 6 --json --out OUT`` exactly as a user runs it, in its own
    interpreter (not this test process, whose earlier tests leave threads, child
    processes and a large heap behind); returns the JSON and the recorded plant state."""

    from pendhil.log import open_session

    proc = run_cli("hil", "--duration", str(RT_SECONDS), "--json", "--out", str(out),
                   timeout=120)
    assert proc.returncode in (0, 1), proc.stderr  # 1: not balanced (judged below)
    d = json.loads(proc.stdout)
    plant = open_session(d["log"]).topic("/plant/state").data
    return d, plant


def test_default_scenario_balances_in_real_time_for_five_seconds(tmp_path):
    """The shipped ``default`` (wire sensors, Kalman) for 6 s on the wall clock through
    ``pendhil hil`` in a fresh process: rig thread, logging on, the issue's watchdog (3
    stale cycles, 5 overruns). It must balance well inside the stroke (|x| < 50 mm,
    |θ| < 50 mrad in the recorded plant state) for at least 5 s.

    Any trip fails the test with its reason and message, except a ``stale``/``overrun``
    trip the runner attributes to a stall (``host_stall``: the loop's cycles started late
    or were skipped, or the rig thread ran late or fell silent) while both threads kept
    cycling. Going safe then is what the issue requires of the loop on any host, and on
    this 2-core VM shared with other jobs it happens now and then; failing the suite for
    it would test the machine. Such a trip still fails the test if the pendulum was not
    balancing before it; it passes if 5 s of balancing came before it; otherwise the run
    is repeated once, and if that stalls too the test is *skipped* with both trip
    messages — reported, never passed without 5 s of balancing. Never excused: the rig's
    own ``rig-fault:CmdTimeout`` (it must not fire on a stall, review defect 1b),
    ``stroke``, ``angle``, ``non-finite``, ``status-timeout``, ``send-error``.
    """
    stalls = []
    for attempt in range(2):
        d, plant = _hil_in_a_fresh_process(tmp_path / str(attempt))
        assert d["mode"] == "realtime" and d["scenario"] == "default"
        ev = d["safety_events"][0] if d["safety_events"] else None
        t_end = ev["t"] - 0.01 if ev is not None else np.inf
        before = plant[plant["t"] < t_end]
        assert len(before) > 0.9 * 1000 * min(t_end, RT_SECONDS) - 20
        # balancing up to the end (or the trip), well inside the stroke
        x_max, th_max = np.abs(before["x"]).max(), np.abs(before["theta"]).max()
        assert x_max < 0.05 and th_max < 0.05, (ev, x_max, th_max)
        if ev is None:
            assert d["balanced"], d["metrics"]
            return
        why = f"{ev['reason']} at {ev['t']:.3f} s: {ev['message']}"
        rig = d["rig"]
        n = RT_SECONDS * 1000
        kept_cycling = (rig["cycles"] > 0.9 * n
                        and d["cycles"] + d["missed_deadlines"] > 0.9 * n)
        assert ev["reason"] in HOST_STALL_TRIPS and ev["host_stall"] and kept_cycling, \
            f"the default scenario tripped in real time: {why} (rig: {rig})"
        if ev["t"] >= BALANCE_SECONDS:
            return  # 5 s balanced, then the loop went safe on a stall as it must
        stalls.append(why)
    pytest.skip("a stall in both attempts before 5 s (the loop went safe as it must): "
                + " | ".join(stalls))


def test_ctrl_c_in_hil_keeps_the_session_as_interrupted(scenario, tmp_path, capsys,
                                                         monkeypatch):
    """Ctrl-C during `pendhil hil`: exit 130, the session so far saved as 'interrupted'
    and named on stderr."""
    from pendhil.hil.runner import HilRunner
    from pendhil.log import open_session

    real = HilRunner.cycle

    def cycle(self, k, t):
        if k == 300:
            raise KeyboardInterrupt
        return real(self, k, t)

    monkeypatch.setattr(HilRunner, "cycle", cycle)
    rc = cli.main(["hil", "--lockstep", "--duration", "1", "--scenario", str(scenario),
                   "--out", str(tmp_path)])
    assert rc == 130
    (path,) = tmp_path.glob("*.mcap")
    assert f"session saved (interrupted): {path}" in capsys.readouterr().err
    s = open_session(path)
    assert s.status == "interrupted" and 0.29 < s.topic("controller").t[-1] < 0.31
