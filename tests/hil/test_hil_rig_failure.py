"""What the HIL runner makes of a rig that fails: a dead rig thread is a rig failure with
its traceback in the session's events (never a host stall), the loop goes safe in the
cycle it notices; a failing shutdown step is logged and the others still run; the fault
injector's own counters are in the result."""

from __future__ import annotations

import logging
import re

import pytest

from pendhil.can.contract import wire_resolution
from pendhil.can.profiles import load_profile
from pendhil.can.secoc import load_key, published_key_file
from pendhil.control import Estimator, StateP
from pendhil.cosim.plant import FmuPlant
from pendhil.design import ackermann
from pendhil.hil.runner import HilRunner, LinkConfig, RunnerTiming
from pendhil.hil.spec import parse_fault
from pendhil.hil.watchdog import WatchdogConfig
from pendhil.loop import ControlLoop
from pendhil.plant import PendulumParams, linear_model

TS = 1e-3
P = PendulumParams(friction="viscous")

KEY = load_key(published_key_file())


class Events:
    """A recorder that keeps the session's events and ignores every other topic."""

    def __init__(self) -> None:
        self.events: list[dict] = []

    def event(self, t: float, level: str, name: str, message: str) -> None:
        self.events.append({"t": t, "level": level, "name": name, "message": message})

    def __getattr__(self, name: str):
        if name == "tick_writer":
            raise AttributeError(name)
        return lambda *a, **k: None


def _runner(*, link: LinkConfig | None = None, make_plant=None, recorder=None,
            disturbance=None, watchdog: WatchdogConfig | None = None) -> HilRunner:
    A, B, _ = linear_model(P)
    K = ackermann(A, B, [-6, -7, -8, -9, -25, -30], ts=TS)
    est = Estimator.kalman(P, TS, resolution=wire_resolution(P.A_p))
    return HilRunner(load_profile("virtual"),
                     lambda rig: ControlLoop(rig, StateP(K, TS, u_min=-2.6, u_max=2.6), est),
                     link=link, params=P, recorder=recorder, disturbance=disturbance,
                     timing=RunnerTiming(rt_priority=0), watchdog=watchdog,
                     make_plant=make_plant or (lambda: FmuPlant(P, start={"theta": 0.002})))


def test_a_dead_rig_thread_is_a_rig_failure_with_its_traceback_not_a_stall():
    class IntegrationFails(FmuPlant):  # the FMU's solver gives up 0.1 s into the run
        steps = 0

        def step(self, dt: float) -> None:
            self.steps += 1
            if self.steps > 100:
                raise ArithmeticError("FMU step failed: step size too small")
            super().step(dt)

    rec = Events()
    # a stale limit far beyond the run: only the rig-failure check can end control
    runner = _runner(recorder=rec,
                     make_plant=lambda: IntegrationFails(P, start={"theta": 0.002}),
                     watchdog=WatchdogConfig(stale_cycles=10_000, overrun_streak=10_000))
    try:
        res = runner.run(0.4)
    finally:
        runner.close()
    assert len(res.safety_events) == 1, res.safety_events
    ev = res.safety_events[0]
    assert ev["reason"] == "rig-failure"
    assert ev["host_stall"] is False
    assert re.search(r"rig failure at rig time 0\.\d{3} s: ", ev["message"])
    assert "ArithmeticError: FMU step failed: step size too small" in ev["message"]
    assert "stall" not in ev["message"]
    assert res.safe_state_reached_s is not None and res.safe_state_reached_s > 0.0
    failures = [e for e in rec.events if e["name"] == "rig.failure"]
    assert len(failures) == 1
    assert "Traceback" in failures[0]["message"] and "in step" in failures[0]["message"]
    assert any(e["name"] == "safety.rig-failure" for e in rec.events)


def test_a_failing_shutdown_step_is_logged_and_the_rest_still_runs(caplog):
    plants: list[FmuPlant] = []

    class UnloadFails(FmuPlant):  # the FMU is freed, then its library reports an error
        def close(self) -> None:
            super().close()
            raise OSError("the FMU library failed to unload")

    def make_plant() -> FmuPlant:
        plants.append(UnloadFails(P))
        return plants[-1]

    runner = _runner(link=LinkConfig(lockstep=True), make_plant=make_plant)
    runner.run(0.01)
    buses = runner.buses
    with caplog.at_level(logging.ERROR, logger="pendhil.hil.runner"):
        runner.close()  # does not raise: every step ran, the failure is in the log
    records = [r for r in caplog.records if "closing the rig's plant failed" in r.message]
    assert len(records) == 1 and records[0].exc_info is not None
    assert "failed to unload" in str(records[0].exc_info[1])
    assert buses._open == []  # the buses were still shut down


def test_the_fault_injectors_own_counters_are_in_the_result():
    runner = _runner(link=LinkConfig(lockstep=True,
                                     faults=[parse_fault("delay:pressure@0.05,d=0.0025")]))
    try:
        res = runner.run(0.1)
    finally:
        runner.close()
    stats = res.extra["fault_bus"]
    assert stats["delayed_send_errors"] == 0
    # the pressure frames of the last 2.5 ms are still held back when the run ends
    assert stats["held"] >= 2
    plain = _runner(link=LinkConfig(lockstep=True))
    try:
        assert plain.run(0.01).extra["fault_bus"] is None
    finally:
        plain.close()


if __name__ == "__main__":
    pytest.main([__file__])


def test_a_rig_that_catches_up_still_sends_one_heartbeat_per_ten_cycles():
    # a stalled real-time rig thread advances several periods in one node cycle
    # (step(periods=3)): 30 rig cycles still carry 3 RigStatus frames after the power-up
    # one — landing on a multiple of 10 is not required (under emulation the old rule
    # sent none for 500 ms and the controller tripped status-timeout)
    import uuid

    import can

    from pendhil.can.contract import load_contract
    from pendhil.can.virtual_rig import VirtualRig

    name = f"hb-{uuid.uuid4().hex[:8]}"
    ctrl = can.Bus(interface="virtual", channel=name)
    node = can.Bus(interface="virtual", channel=name)
    plant = FmuPlant(P)
    try:
        rig = VirtualRig(node, plant, params=P, key=KEY)
        rig.begin()
        for _ in range(10):
            rig.step(periods=3)
        assert rig.cycles == 30
        status_id = load_contract().status.frame_id
        ids = []
        while (msg := ctrl.recv(0)) is not None:
            ids.append(msg.arbitration_id)
        assert ids.count(status_id) == 1 + 30 // 10
    finally:
        plant.close()
        node.shutdown()
        ctrl.shutdown()
