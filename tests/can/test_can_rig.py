"""ControllerNode over a real python-can bus: classification, SI values, staleness, valve frames.

Written once, run on every interface: python-can ``virtual`` here, SocketCAN ``vcan0``
where it exists (skipped with the reason otherwise). The frames the "rig" sends are built
with cantools from the DBC (an independent encoder), not with our codec.
"""

from __future__ import annotations

import math
import time
import uuid

import can
import cantools
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

from pendhil.can.contract import load_contract
from pendhil.can.controller_node import ControllerNode
from pendhil.can.e2e import FrameClass
from pendhil.can.faults import Fault, FaultBus
from pendhil.can.node import ARM_FRAMES, RESET_FRAMES
from pendhil.can.profiles import socketcan_unavailable
from pendhil.can.secoc import load_key, published_key_file
from pendhil.plant import PendulumParams

CONTRACT = load_contract()
DB = cantools.database.load_file(str(CONTRACT.path))

KEY = load_key(published_key_file())




INTERFACES = [
    pytest.param("virtual", id="virtual"),
    pytest.param("socketcan", id="socketcan-vcan0", marks=pytest.mark.vcan),
]


class Pair:
    """Two nodes on one bus: ``ctrl`` (the loop's side) and ``rig`` (test's side)."""

    def __init__(self, interface: str) -> None:
        if interface == "socketcan":
            reason = socketcan_unavailable()
            if reason:
                pytest.skip(f"socketcan on vcan0 unavailable: {reason}")
            self.ctrl = can.Bus(interface="socketcan", channel="vcan0")
            self.rig = can.Bus(interface="socketcan", channel="vcan0")
            self.settle = 0.05
        else:
            ch = f"test-{uuid.uuid4().hex[:8]}"
            self.ctrl = can.Bus(interface="virtual", channel=ch)
            self.rig = can.Bus(interface="virtual", channel=ch)
            self.settle = 0.0

    def close(self) -> None:
        self.ctrl.shutdown()
        self.rig.shutdown()


@pytest.fixture(params=INTERFACES)
def pair(request):
    p = Pair(request.param)
    yield p
    p.close()


def _e2e(name: str, values: dict, counter: int) -> bytes:
    """Encode with cantools and protect with cantools' profile-2 CRC (reference path)."""
    msg = DB.get_message_by_name(name)
    codec = CONTRACT.by_id[msg.frame_id]
    data = bytearray(msg.encode({**{s.name: 0 for s in msg.signals}, **values,
                                 f"{name}_Counter": counter, f"{name}_CRC": 0}))
    data[0] = compute_profile2_crc(bytes(data), codec.data_ids[counter])
    return bytes(data)


def _send(bus, name, values, counter, *, data=None):
    msg = DB.get_message_by_name(name)
    bus.send(can.Message(arbitration_id=msg.frame_id,
                         data=data if data is not None else _e2e(name, values, counter),
                         is_extended_id=False))


ENC = {"Position": 0.01234, "Angle": -0.0314, "PositionValid": 1, "AngleValid": 1}
PRES = {"PressureA": 612340, "PressureB": 487660, "Supply": 1_000_000, "PressureAValid": 1,
        "PressureBValid": 1, "SupplyValid": 1}


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _rig(pair, clock, **kw):
    return ControllerNode(pair.ctrl, clock=clock, settle=pair.settle, **kw, key=KEY)


def test_read_gives_si_values_from_the_frames(pair):
    clock = Clock()
    rig = _rig(pair, clock)
    _send(pair.rig, "Encoder", ENC, 0)
    _send(pair.rig, "Pressure", PRES, 0)
    m = rig.read()
    assert m.valid
    assert m.x == pytest.approx(0.01234, abs=5e-6)
    assert m.theta == pytest.approx(-0.0314, abs=2 * math.pi / 40000)
    A_p = PendulumParams().A_p
    assert m.F == pytest.approx(A_p * (612340 - 487660), abs=A_p * 40)
    assert m.state is None and m.t_rx == 0.0


def test_measurement_time_is_the_encoders_sample_time(pair):
    # loop.Measurement.t is the sample time (the encoder's SampleTime on our clock), t_rx
    # the arrival. Frames arrive at k ms stamped k ms (1 ms link, the usual transit as the
    # baseline); each cycle the loop reads 0.4 ms after the arrival: t stays the arrival,
    # not the read time. Then one encoder frame is held back 2 ms on the way (stamp 4 ms,
    # arrives at 6 ms): t is its stamp mapped onto our clock (4 ms), t_rx the arrival.
    clock = Clock()
    rig = _rig(pair, clock, max_age=0.0015)

    def frames(k, stamp_ms, counter, which=("Encoder", "Pressure")):
        stamp = stamp_ms * 1e-3
        if "Encoder" in which:
            _send(pair.rig, "Encoder", {**ENC, "Encoder_SampleTime": stamp}, counter)
        if "Pressure" in which:
            _send(pair.rig, "Pressure", {**PRES, "Pressure_SampleTime": (round(stamp * 1e6) >> 8)
                                         * 256e-6}, counter)
        time.sleep(pair.settle)
        clock.t = k * 1e-3
        rig.poll()  # the frames arrive (drained) at k ms

    for k in range(4):
        frames(k, k, k)
        clock.t = k * 1e-3 + 4e-4
        m = rig.read()
        assert m.valid
        assert m.t == pytest.approx(k * 1e-3, abs=1e-9)
        assert m.t_rx == pytest.approx(k * 1e-3, abs=1e-9)
    frames(5, 5, 4, ("Pressure",))  # cycle 4's encoder frame is held back ...
    frames(6, 4, 4, ("Encoder",))  # ... and arrives at 6 ms with its 4 ms stamp
    m = rig.read()
    # (the transit baseline may creep 1 ms/s for clock drift: 4 µs over these 4 ms)
    assert m.t == pytest.approx(4e-3, abs=1e-5)
    assert m.t_rx == pytest.approx(6e-3, abs=1e-9)
    assert not m.valid  # the sample is 2 ms old: stale although it just arrived


def test_every_frame_class_is_counted(pair):
    clock = Clock()
    rig = _rig(pair, clock)
    _send(pair.rig, "Encoder", ENC, 3)          # ok (first)
    _send(pair.rig, "Encoder", ENC, 4)          # ok
    _send(pair.rig, "Encoder", ENC, 4)          # repeated
    _send(pair.rig, "Encoder", ENC, 7)          # wrong sequence (2 lost)
    bad = bytearray(_e2e("Encoder", ENC, 8))
    bad[3] ^= 0x01
    _send(pair.rig, "Encoder", None, 8, data=bytes(bad))        # crc error
    _send(pair.rig, "Pressure", None, 0, data=_e2e("Pressure", PRES, 0)[:6])  # length
    pair.rig.send(can.Message(arbitration_id=0x7F0, data=b"\x01", is_extended_id=False))
    rig.read()
    time.sleep(pair.settle)
    rig.read()
    counts = rig.frame_counts()
    assert {k: counts[k] for k in ("ok", "repeated", "wrong_sequence", "crc_error",
                                   "wrong_length", "unknown_id")} == {
        "ok": 2, "repeated": 1, "wrong_sequence": 1, "crc_error": 1, "wrong_length": 1,
        "unknown_id": 1}
    assert counts["lost"] == 2
    log = rig.drain_log()
    assert [r[3] for r in log if r[4]] == [FrameClass.OK, FrameClass.OK, FrameClass.REPEATED,
                                           FrameClass.WRONG_SEQUENCE, FrameClass.CRC_ERROR,
                                           FrameClass.WRONG_LENGTH, FrameClass.UNKNOWN_ID]


def test_stale_after_max_age(pair):
    clock = Clock()
    rig = _rig(pair, clock, max_age=0.0015)
    _send(pair.rig, "Encoder", ENC, 0)
    _send(pair.rig, "Pressure", PRES, 0)
    assert rig.read().valid
    clock.t = 0.0015
    assert rig.read().valid
    clock.t = 0.0016
    m = rig.read()
    assert not m.valid and m.x == pytest.approx(0.01234, abs=5e-6)  # old data, flagged
    # a sensor that reports itself invalid makes the measurement invalid too
    _send(pair.rig, "Encoder", {**ENC, "AngleValid": 0}, 1)
    _send(pair.rig, "Pressure", PRES, 1)
    assert not rig.read().valid


def test_repeated_frames_do_not_refresh_the_sample(pair):
    clock = Clock()
    rig = _rig(pair, clock, max_age=0.0015)
    _send(pair.rig, "Encoder", ENC, 5)
    _send(pair.rig, "Pressure", PRES, 5)
    rig.read()
    for k in range(1, 4):  # a stuck counter: intact frames, never accepted again
        clock.t = k * 0.001
        _send(pair.rig, "Encoder", ENC, 5)
        _send(pair.rig, "Pressure", PRES, 5 + k)
        m = rig.read()
    assert not m.valid
    assert rig.frame_counts()["repeated"] == 3


def _recv_valve(pair):
    msg = pair.rig.recv(1.0)
    if msg is not None and msg.arbitration_id == CONTRACT.sync.frame_id:
        msg = pair.rig.recv(1.0)  # the session's FreshnessSync comes first
    assert msg is not None and msg.arbitration_id == CONTRACT.valve.frame_id
    return DB.decode_message(msg.arbitration_id, msg.data, decode_choices=False), msg


def test_write_sends_one_protected_frame_per_call(pair):
    rig = _rig(pair, Clock())
    for k, u in enumerate([0.0, 1.2345, -6.0, 7.0]):
        rig.write(u)
        sig, msg = _recv_valve(pair)
        assert sig["ValveCmd_Counter"] == k
        assert msg.data[0] == compute_profile2_crc(bytes(msg.data),
                                                   CONTRACT.valve.data_ids[k])
        assert sig["Enable"] == 1
        assert sig["Voltage"] == pytest.approx(min(10.0, max(0.0, 5.0 + u)), abs=1e-4)
    assert pair.rig.recv(0.01) is None  # nothing else: no periodic task
    rig.write(math.nan)  # a non-finite command goes out as SAFE
    sig, _ = _recv_valve(pair)
    assert (sig["Enable"], sig["Voltage"]) == (0, 5.0)


def test_safe_latches_and_restart_is_explicit(pair):
    rig = _rig(pair, Clock())
    rig.safe()
    sig, _ = _recv_valve(pair)
    assert (sig["Enable"], sig["Voltage"], sig["FaultReset"]) == (0, 5.0, 0)
    rig.safe()  # idempotent: no second frame
    rig.write(2.0)
    sig, _ = _recv_valve(pair)
    assert (sig["Enable"], sig["Voltage"]) == (0, 5.0)
    assert rig.applied() == 0.0
    rig.restart()  # the rig's reset sequence: RESET_FRAMES SAFE frames, then the edge
    for _ in range(RESET_FRAMES):
        sig, _ = _recv_valve(pair)
        assert (sig["Enable"], sig["Voltage"], sig["FaultReset"]) == (0, 5.0, 0)
    sig, _ = _recv_valve(pair)
    assert (sig["Enable"], sig["FaultReset"]) == (0, 1)
    for k in range(ARM_FRAMES):  # the rig obeys ENABLE from the ARM_FRAMES-th on
        rig.write(2.0)
        sig, _ = _recv_valve(pair)
        assert (sig["Enable"], sig["Voltage"]) == (1, pytest.approx(7.0))
        assert rig.applied() == (pytest.approx(2.0, abs=1e-4) if k == ARM_FRAMES - 1
                                 else 0.0), k


def test_send_errors_are_counted_not_raised(pair):
    clock = Clock()
    bus = FaultBus(pair.ctrl, [Fault("send-error", "valve", 0.0, 0.0025)], clock=clock)
    rig = ControllerNode(bus, clock=clock, settle=pair.settle, key=KEY)
    for k in range(4):
        clock.t = k * 0.001
        rig.write(0.5)
    assert (rig.send_errors, rig.sent, rig.send_error_streak) == (3, 1, 0)
    bus.shutdown()


def test_rig_status_faults_and_heartbeat(pair):
    clock = Clock()
    rig = _rig(pair, clock)
    assert rig.rig_fault() is None  # no heartbeat yet, but not overdue
    _send(pair.rig, "RigStatus", {"State": 2, "ValveApplied": 5.5}, 0)
    rig.read()
    assert rig.rig_fault() is None
    st = rig.status()
    assert st.state == 2 and st.valve_applied == pytest.approx(5.5)
    _send(pair.rig, "RigStatus", {"State": 3, "CmdTimeout": 1}, 1)
    rig.read()
    assert rig.rig_fault() is None  # one frame: unconfirmed
    assert "unconfirmed: 1 of 2" in rig.unconfirmed_status()
    _send(pair.rig, "RigStatus", {"State": 3, "CmdTimeout": 1}, 2)
    rig.read()
    assert rig.rig_fault() == "rig-fault:CmdTimeout" and rig.unconfirmed_status() is None
    clock.t = 1.0
    assert rig.rig_fault() == "status-timeout"


class _FlakyBus(can.BusABC):
    """A bus whose recv raises every third call (a driver hiccup)."""

    def __init__(self, inner):
        self.inner = inner
        self.calls = 0
        super().__init__(channel="flaky")

    def send(self, msg, timeout=None):
        self.inner.send(msg, timeout)

    def _recv_internal(self, timeout):
        self.calls += 1
        if self.calls % 3 == 0:
            raise can.CanOperationError("injected driver error")
        return self.inner.recv(timeout), False


def test_listener_thread_survives_bus_errors(pair):
    flaky = _FlakyBus(pair.ctrl)
    rig = ControllerNode(flaky, threaded=True, key=KEY)
    try:
        for k in range(20):
            _send(pair.rig, "Encoder", ENC, k & 15)
            time.sleep(0.002)
        deadline = time.monotonic() + 2.0
        while rig.frame_counts()["ok"] < 20 and time.monotonic() < deadline:
            time.sleep(0.01)
        counts = rig.frame_counts()
        assert counts["bus_errors"] > 0  # errors happened …
        assert counts["ok"] == 20  # … and every frame still arrived and was classified
    finally:
        rig.close()
        flaky.shutdown()


def test_virtual_rig_stamps_both_sensor_frames_with_one_clock_reading():
    # the contract (drivers/README.md, rig rule 4): Pressure.SampleTime is the high byte
    # of the Encoder's SampleTime of the same cycle; both wrap at 65.536 ms. Decoded here
    # with cantools, not with our codec.
    from pendhil.can.virtual_rig import VirtualRig
    from pendhil.cosim.plant import FmuPlant

    enc_sig = DB.get_message_by_name("Encoder").get_signal_by_name("Encoder_SampleTime")
    pres_sig = DB.get_message_by_name("Pressure").get_signal_by_name("Pressure_SampleTime")
    assert enc_sig.scale * 2 ** enc_sig.length == pytest.approx(pres_sig.scale
                                                                 * 2 ** pres_sig.length)
    ch = f"stamps-{uuid.uuid4().hex[:8]}"
    rig_bus = can.Bus(interface="virtual", channel=ch)
    ctrl = can.Bus(interface="virtual", channel=ch)
    plant = FmuPlant()
    try:
        vr = VirtualRig(rig_bus, plant, key=KEY)
        vr.begin()
        for _ in range(300):  # 300 ms: the µs stamp wraps 4 times
            vr.step()
        frames = []
        while (m := ctrl.recv(0)) is not None:
            frames.append(m)
    finally:
        plant.close()
        rig_bus.shutdown()
        ctrl.shutdown()
    enc = [DB.decode_message(m.arbitration_id, m.data, scaling=False) for m in frames
           if m.arbitration_id == 0x110]
    pres = [DB.decode_message(m.arbitration_id, m.data, scaling=False) for m in frames
            if m.arbitration_id == 0x111]
    assert len(enc) == len(pres) == 301
    for k, (e, p) in enumerate(zip(enc, pres, strict=True)):
        assert e["Encoder_SampleTime"] == (k * 1000) % 65536  # rig time k ms in µs, wrapped
        assert p["Pressure_SampleTime"] == e["Encoder_SampleTime"] >> 8


def test_a_saturated_position_is_not_a_measurement(pair):
    # The DBC's Position covers −0.32768 … 0.32767 m (16 bit, 10 µm); a rig whose slider
    # is beyond that sends the range's end. A position at either end, or one count inside
    # it, makes the measurement invalid (the stale watchdog takes over); two counts inside
    # is a reading. The range and the frames come from cantools, not from our codec.
    sig = DB.get_message_by_name("Encoder").get_signal_by_name("Position")
    lo, hi, q = sig.minimum, sig.maximum, sig.scale
    assert (lo, hi) == (-0.32768, 0.32767)
    clock = Clock()
    rig = _rig(pair, clock)
    cases = [(hi, False), (hi - q, False), (hi - 2 * q, True), (0.0, True),
             (lo + 2 * q, True), (lo + q, False), (lo, False)]
    for k, (x, valid) in enumerate(cases):  # (all at t = 0: nothing is stale)
        _send(pair.rig, "Encoder", {**ENC, "Position": x}, k)
        _send(pair.rig, "Pressure", PRES, k)
        time.sleep(pair.settle)
        m = rig.read()
        assert m.x == pytest.approx(x, abs=q / 2)
        assert m.valid is valid, (x, rig.staleness())
        assert ("saturated" in rig.staleness()) is (not valid)


def test_one_forged_rig_status_is_no_diagnosis(pair):
    # a healthy heartbeat, one frame (CRC and counter right) that claims OverPressure,
    # the healthy heartbeat again: never a rig fault, and said to be unconfirmed
    clock = Clock()
    rig = _rig(pair, clock)
    for k, values in enumerate([{"State": 2}, {"State": 2}, {"State": 3, "OverPressure": 1},
                                {"State": 2}]):
        clock.t = 0.01 * k
        _send(pair.rig, "RigStatus", values, k)
        rig.read()
        assert rig.rig_fault() is None, k
        if k == 2:
            assert "OverPressure — unconfirmed" in rig.unconfirmed_status()
    assert rig.unconfirmed_status() is None
    # a gap in the counters does not make two frames consecutive evidence
    _send(pair.rig, "RigStatus", {"State": 3, "OverPressure": 1}, 4)
    _send(pair.rig, "RigStatus", {"State": 3, "OverPressure": 1}, 6)
    rig.read()
    assert rig.rig_fault() is None


def _enc_at(pair, counter, stamp):
    _send(pair.rig, "Encoder", {**ENC, "Encoder_SampleTime": stamp}, counter)


def test_one_forged_sample_time_neither_moves_the_baseline_nor_is_held_back(pair):
    clock = Clock()
    rig = _rig(pair, clock)
    k = 0

    def cycle(stamp_offset=0.0):
        nonlocal k
        clock.t = 0.001 * k
        us = round((clock.t + stamp_offset) * 1e6) % 65536
        _enc_at(pair, k & 15, us * 1e-6)
        us_p = round(clock.t * 1e6) % 65536  # the pressure frames stay genuine
        _send(pair.rig, "Pressure", {**PRES, "Pressure_SampleTime": (us_p >> 8) * 256e-6}, k & 15)
        rig.read()
        k += 1

    for _ in range(5):
        cycle()
    late0 = rig.listener.late
    cycle(+0.030)  # a stamp 30 ms "in the future": would lower the baseline by 30 ms
    for _ in range(5):
        cycle()  # genuine frames: not late
    assert rig.listener.late == late0
    cycle(-0.004)  # one frame whose stamp says it was held back 4 ms
    assert rig.listener.late == late0 + 1
    text = rig.staleness()
    assert "encoder sample 4.0 ms old" in text
    assert "unconfirmed: 1 late frame" in text and ": held back on the way" not in text
    cycle(-0.004)  # a second one in a row: now it is evidence
    assert "(arrived 0.0 ms ago: held back on the way)" in rig.staleness()
