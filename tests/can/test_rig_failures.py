"""Nothing on the rig side fails silently: the rig thread's exception is kept with its
traceback, bus errors are counted and logged, FaultBus owns and shuts down its bus."""

from __future__ import annotations

import logging
import time
import uuid

import can
import pytest

from pendhil.can.contract import load_contract
from pendhil.can.faults import Fault, FaultBus
from pendhil.can.secoc import load_key, published_key_file
from pendhil.can.virtual_rig import VirtualRig
from pendhil.cosim.plant import FmuPlant
from pendhil.plant import PendulumParams

C = load_contract()

KEY = load_key(published_key_file())


def _pair() -> tuple[can.BusABC, can.BusABC]:
    name = f"fail-{uuid.uuid4().hex[:8]}"
    return (can.Bus(interface="virtual", channel=name),
            can.Bus(interface="virtual", channel=name))


def test_an_exception_in_the_rig_thread_is_kept_with_its_traceback(caplog):
    ctrl, node = _pair()
    p = PendulumParams(friction="viscous")
    plant = FmuPlant(p)

    def disturbance_table_ends(t: float) -> tuple[float, float]:
        if t > 0.005:
            raise IndexError("disturbance table has no entry past 5 ms")
        return 0.0, 0.0

    rig = VirtualRig(node, plant, params=p, disturbance=disturbance_table_ends, key=KEY)
    try:
        with caplog.at_level(logging.ERROR, logger="pendhil.can.rig_thread"):
            rig.realtime.start(time.perf_counter())
            for _ in range(400):  # the thread dies within its first cycles
                if rig.realtime.failure is not None:
                    break
                time.sleep(0.005)
            rig.realtime.stop()
        f = rig.realtime.failure
        assert f is not None and not rig.realtime.alive()
        assert f.message == "IndexError: disturbance table has no entry past 5 ms"
        assert "disturbance_table_ends" in f.traceback and "Traceback" in f.traceback
        assert f.t == pytest.approx(0.005, abs=0.0015)
        ev = f.event()
        assert ev["level"] == "error" and ev["name"] == "rig.failure"
        assert "disturbance_table_ends" in ev["message"]
        assert rig.summary()["failure"] == f.message
        assert any("virtual rig thread failed" in r.message for r in caplog.records)
    finally:
        rig.realtime.stop()  # (before the plant goes: never step a closed FMU)
        plant.close()
        ctrl.shutdown()
        node.shutdown()


def test_receive_and_send_errors_of_the_rig_are_counted_and_logged(caplog):
    ctrl, node = _pair()
    p = PendulumParams(friction="viscous")
    plant = FmuPlant(p)
    rig = VirtualRig(node, plant, params=p, key=KEY)
    try:
        rig.begin()
        node.shutdown()  # the node's interface went away
        with caplog.at_level(logging.WARNING, logger="pendhil.can.rig_thread"):
            rig.step()
            rig.step()
        s = rig.summary()
        assert s["receive_errors"] == 2 and s["send_errors"] == 4  # 2 cycles x 2 frames
        assert isinstance(rig.last_receive_error, can.CanError)
        msgs = [r.message for r in caplog.records]
        assert any("receive error 1" in m for m in msgs)
        assert any("send error 1" in m for m in msgs)
    finally:
        plant.close()
        ctrl.shutdown()


def test_fault_bus_shuts_down_the_bus_it_wraps():
    ctrl, node = _pair()
    with FaultBus(ctrl, [Fault("drop", "encoder", 0.0, None, {"p": 0.5})],
                  clock=lambda: 0.0) as bus:
        bus.send(can.Message(arbitration_id=C.valve.frame_id, data=bytes(4),
                             is_extended_id=False))
    assert node.recv(0.1) is not None
    with pytest.raises(can.CanOperationError):  # the wrapped bus is shut down
        ctrl.send(can.Message(arbitration_id=1, data=b"", is_extended_id=False))
    bus.shutdown()  # idempotent
    node.shutdown()


def test_a_delayed_frame_that_cannot_be_sent_is_counted_and_logged(caplog):
    ctrl, node = _pair()
    t = [0.0]
    bus = FaultBus(ctrl, [Fault("delay", "valve", 0.0, None, {"d": 0.002})],
                   clock=lambda: t[0])
    msg = can.Message(arbitration_id=C.valve.frame_id, data=bytes(4), is_extended_id=False)
    bus.send(msg)  # held back 2 ms
    assert bus.stats() == {"delayed_send_errors": 0, "held": 1}
    ctrl.shutdown()  # the adapter went away meanwhile
    t[0] = 0.003
    with caplog.at_level(logging.WARNING, logger="pendhil.can.faults"):
        bus.send(msg)  # held back too; releases the first, whose send fails
    assert bus.stats() == {"delayed_send_errors": 1, "held": 1}
    assert isinstance(bus.last_send_error, can.CanError)
    assert any("delayed frame could not be sent" in r.message for r in caplog.records)
    bus.shutdown()
    node.shutdown()
