"""The HIL loop over the bus: lock-step against the direct co-simulation, every fault
class, the rig's own timeout (the CLI and its log: test_hil_cli.py; real time:
test_hil_realtime.py).

Lock-step is deterministic, so the assertions are exact about what happened (classes,
events, cycles); nothing here asserts timing (that is ``benchmarks/hil_timing.py``).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from helpers.hil_session import TS, wire_resolution
from helpers.hil_session import run_lockstep as _run
from pendhil.can.contract import STATE_FAULT, STATE_SAFE, load_contract
from pendhil.can.secoc import CommandSigner, load_key, published_key_file
from pendhil.hil.runner import LinkConfig
from pendhil.hil.spec import parse_fault
from pendhil.hil.watchdog import WatchdogConfig
from pendhil.plant import PendulumParams

KEY = load_key(published_key_file())
C = load_contract()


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
    from pendhil.plant import linear_model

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


