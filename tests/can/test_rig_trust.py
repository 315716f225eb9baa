"""The virtual rig obeys only a live, enabled controller (the rig node's state machine).

Every case drives the real :class:`VirtualRig` (plant FMU behind it) over python-can's
``virtual`` bus in lock-step: frames are sent, one node cycle runs, and what the node
applied to the valve is checked against the DBC and drivers/README.md's state machine.
"""

from __future__ import annotations

import random
import uuid

import can
import pytest

from pendhil.can.contract import (
    STATE_ACTIVE,
    STATE_FAULT,
    STATE_SAFE,
    VALVE_NEUTRAL,
    load_contract,
)
from pendhil.can.e2e import protect
from pendhil.can.node import ARM_FRAMES, RESET_FRAMES
from pendhil.can.secoc import CommandSigner, load_key, published_key_file
from pendhil.can.virtual_rig import VirtualRig
from pendhil.cosim.plant import FmuPlant
from pendhil.plant import PendulumParams

C = load_contract()
V = C.valve
V_LO, V_HI = C.signal_range("valve", "Voltage")  # 0 … 10 V from the DBC
KEY = load_key(published_key_file())


class Link:
    """A controller end and the rig node on one private virtual bus."""

    def __init__(self, **rig_options: bool) -> None:
        name = f"trust-{uuid.uuid4().hex[:8]}"
        self.ctrl = can.Bus(interface="virtual", channel=name)
        self.node = can.Bus(interface="virtual", channel=name)
        p = PendulumParams(friction="viscous")
        self.plant = FmuPlant(p)
        self.rig = VirtualRig(self.node, self.plant, params=p, key=KEY, **rig_options)
        self.counter = 0
        # the controller's key holder: the freshness epoch first (as CanRig does)
        self.signer = CommandSigner(KEY, V, C.sync)
        self.ctrl.send(can.Message(arbitration_id=C.sync.frame_id,
                                   data=self.signer.sync(0), is_extended_id=False))
        self.rig.begin()

    def sign(self, data: bytearray) -> bytearray:
        """MAC and CRC for the counter in ``data`` (the freshness counter follows it: a
        repeat reuses the last one, a skip skips as many)."""
        sg, c = self.signer, data[1] & 0x0F
        d = (c - sg.m) % 16
        sg.m = sg.m - 1 if d == 15 else sg.m + d
        return sg.sign(data)

    def command(self, enable: int, volts: float = VALVE_NEUTRAL, reset: int = 0,
                step: bool = True, counter: int | None = None) -> None:
        """One valid valve frame with the next counter (or ``counter``), then a cycle."""
        c = self.counter if counter is None else counter
        self.counter = (c + 1) & 0x0F
        self.send(self.sign(V.pack_values(c, enable, reset, volts, 0)))
        if step:
            self.rig.step()

    def send(self, data: bytes | bytearray, **flags: bool) -> None:
        flags.setdefault("is_extended_id", False)  # (python-can's default is 29 bit)
        self.ctrl.send(can.Message(arbitration_id=V.frame_id, data=data, check=False,
                                   **flags))

    def raw_frame(self, voltage_raw: int, enable: int = 1, reset: int = 0,
                  extra_bits: int = 0) -> bytearray:
        """A ValveCmd with a raw Voltage (any 16-bit value), E2E-protected with the next
        counter: a frame that passes CRC, counter and MAC."""
        data = bytearray(V.pack_raw([0, self.counter, enable, reset, voltage_raw, 0]))
        data[1] |= extra_bits
        self.counter = (self.counter + 1) & 0x0F
        return self.sign(data)

    def close(self) -> None:
        self.plant.close()
        self.ctrl.shutdown()
        self.node.shutdown()


@pytest.fixture
def link():
    lk = Link()
    yield lk
    lk.close()


def _active(lk: Link, volts: float = 5.1) -> None:
    for _ in range(ARM_FRAMES):
        lk.command(1, volts)
    assert lk.rig.state == STATE_ACTIVE and lk.rig.valve == pytest.approx(volts)


# ---- (a) values outside the DBC's range --------------------------------------------
@pytest.mark.parametrize("raw", [50001, 52000, 65535])
def test_voltage_beyond_the_dbc_range_is_refused_not_clamped(link, raw):
    _active(link)
    link.send(link.raw_frame(raw))  # 10.0002 … 13.107 V: passes CRC and counter
    link.rig.step()
    rig = link.rig
    assert rig.valve == pytest.approx(5.1)  # the last valid command, not 10 V or 13.1 V
    assert rig.gate.rejected["out_of_range"] == 1 and rig.cmd_errors == 1
    assert rig.summary()["cmd_rejected"]["out_of_range"] == 1


def test_voltage_at_the_dbc_limit_is_obeyed(link):
    _active(link)
    link.send(link.raw_frame(50000))  # exactly 10 V
    link.rig.step()
    assert link.rig.valve == pytest.approx(V_HI) and link.rig.cmd_errors == 0


def test_reserved_bits_set_refuse_the_frame(link):
    _active(link)
    link.send(link.raw_frame(30000, extra_bits=0x40))  # bit 14: no signal there
    link.rig.step()
    assert link.rig.valve == pytest.approx(5.1)
    assert link.rig.gate.rejected["reserved_bits"] == 1


# ---- (b) frames that are never a DBC frame -----------------------------------------
@pytest.mark.parametrize("flags, kind", [
    ({"is_extended_id": True}, "extended_id"),
    ({"is_remote_frame": True}, "remote_frame"),
    ({"is_error_frame": True}, "error_frame"),
    ({"is_fd": True}, "fd_frame"),
])
@pytest.mark.parametrize("state", ["safe", "active"])
def test_wrong_frame_types_are_never_taken_as_valve_commands(link, flags, kind, state):
    if state == "active":
        _active(link)
    else:
        link.command(0)
    before = link.rig.valve
    # a perfect ENABLE command for 7 V with the next counter, in the wrong kind of frame
    for _ in range(ARM_FRAMES + 1):
        link.send(link.sign(V.pack_values(link.counter, 1, 0, 7.0, 0)), **flags)
        link.counter = (link.counter + 1) & 0x0F
        link.rig.step()
    assert link.rig.valve == before and link.rig.valve != pytest.approx(7.0)
    assert link.rig.gate.rejected[kind] == ARM_FRAMES + 1


# ---- (c) deliberate sequences ------------------------------------------------------
def test_leaving_safe_needs_a_run_of_enable_frames(link):
    link.command(0)  # the controller is SAFE
    assert link.rig.state == STATE_SAFE
    for n in range(1, ARM_FRAMES):
        link.command(1, 6.0)
        assert link.rig.state == STATE_SAFE and link.rig.valve == VALVE_NEUTRAL, n
    link.command(1, 6.0)
    assert link.rig.state == STATE_ACTIVE and link.rig.valve == pytest.approx(6.0)


def test_one_forged_enable_between_safe_frames_does_nothing(link):
    for _ in range(5):
        link.command(0)
    # a forged ENABLE that passes CRC with exactly the next counter, then the real SAFE
    # stream goes on (its next frame repeats the forged counter: rejected as repeated)
    forged = link.counter
    link.command(1, 9.0)
    assert link.rig.valve == VALVE_NEUTRAL and link.rig.state == STATE_SAFE
    link.command(0, counter=forged)
    for _ in range(3):
        link.command(0)
    assert link.rig.valve == VALVE_NEUTRAL and link.rig.state == STATE_SAFE


def test_a_gap_in_the_counters_restarts_the_run(link):
    link.command(0)
    link.command(1, 6.0)
    link.command(1, 6.0, counter=(link.counter + 1) & 0x0F)  # one frame skipped
    assert link.rig.state == STATE_SAFE  # the run is 1 again, not 2
    for _ in range(ARM_FRAMES - 1):
        link.command(1, 6.0)
    assert link.rig.state == STATE_ACTIVE


def _latch_timeout(lk: Link) -> None:
    _active(lk)
    for _ in range(lk.rig.timeout_cycles + 1):
        lk.rig.step()  # the controller fell silent
    assert lk.rig.state == STATE_FAULT and "CmdTimeout" in lk.rig.latched


def test_fault_reset_needs_a_safe_run_and_an_edge(link):
    _latch_timeout(link)
    link.command(0, reset=1)  # straight away, no SAFE run before it: refused
    assert link.rig.state == STATE_FAULT
    for _ in range(RESET_FRAMES):
        link.command(0)
    link.command(0, reset=1)  # the edge after the run: cleared
    assert link.rig.state == STATE_SAFE and not link.rig.latched
    assert link.rig.resets == 1
    _active(link)
    _latch_timeout(link)
    for _ in range(5):  # a held FaultReset bit does not clear again
        link.command(0, reset=1)
    assert link.rig.state == STATE_FAULT and link.rig.resets == 1


@pytest.mark.parametrize("enable, volts", [(1, VALVE_NEUTRAL), (0, 5.2)])
def test_fault_reset_only_in_a_neutral_safe_command(link, enable, volts):
    _latch_timeout(link)
    for _ in range(RESET_FRAMES):
        link.command(0)
    link.command(enable, volts, reset=1)
    assert link.rig.state == STATE_FAULT and link.rig.resets == 0


def test_strict_init_needs_the_run_from_power_up():
    lk = Link(strict_init=True)
    try:
        lk.command(1, 6.0)
        assert lk.rig.state == STATE_SAFE and lk.rig.valve == VALVE_NEUTRAL
        for _ in range(ARM_FRAMES - 1):
            lk.command(1, 6.0)
        assert lk.rig.state == STATE_ACTIVE
    finally:
        lk.close()


# ---- a seeded flood of random frames ------------------------------------------------
def _random_frame(rng: random.Random) -> can.Message:
    """A random frame: mostly the valve's ID, also any 11- or 29-bit ID, now and then a
    remote, error or FD frame, random length and bytes. One in eight gets the CRC right
    for whatever counter it carries (a random frame passes CRC-8 once in 256 times; the
    higher rate makes the flood's lucky frames plentiful) — none has the key, so none
    passes the MAC."""
    r = rng.random()
    ext = r > 0.9
    fid = V.frame_id if r < 0.75 else rng.randrange(1 << (29 if ext else 11))
    n = V.length if rng.random() < 0.8 else rng.randrange(9)
    data = bytearray(rng.randbytes(n))
    if n == V.length and rng.random() < 0.125:
        protect(data, data[1] & 0x0F, V.data_ids)
    kind = rng.random()
    return can.Message(arbitration_id=fid, data=data, is_extended_id=ext,
                       is_remote_frame=0.95 < kind < 0.97, is_error_frame=kind >= 0.99,
                       is_fd=0.97 <= kind < 0.99, check=False)


@pytest.mark.parametrize("case", ["safe", "fault", "active", "strict-init"])
def test_random_flood_never_enables_clears_or_leaves_the_range(case):
    rng = random.Random(f"flood-{case}")
    lk = Link(**({"strict_init": True} if case == "strict-init" else {}))
    try:
        if case == "fault":
            _latch_timeout(lk)
        elif case == "active":
            _active(lk, 5.3)
        elif case == "safe":
            lk.command(0)
        accepted_before = lk.rig.rx_counts[0]
        for _ in range(1500):
            for _ in range(20):
                lk.ctrl.send(_random_frame(rng))
            if case in ("safe", "active"):  # the live controller's own frame
                lk.command(1 if case == "active" else 0, 5.3, step=False)
            lk.rig.step()
            rig = lk.rig
            assert V_LO <= rig.valve <= V_HI, rig.valve
            # a lucky frame fails its MAC: the node latches CmdAuthError (FAULT)
            if case == "safe":
                assert rig.state in (STATE_SAFE, STATE_FAULT)
                assert rig.valve == VALVE_NEUTRAL
            elif case == "fault":
                assert rig.state == STATE_FAULT and "CmdTimeout" in rig.latched
            elif case == "strict-init":
                assert rig.state != STATE_ACTIVE, rig.state
                assert rig.valve == VALVE_NEUTRAL
            elif case == "active":
                assert rig.valve in (pytest.approx(5.3), VALVE_NEUTRAL)
                if rig.state == STATE_FAULT:
                    assert "CmdAuthError" in rig.latched or "SecondSender" in rig.latched
        assert lk.rig.resets == 0
        assert lk.rig.state == STATE_FAULT and "CmdAuthError" in lk.rig.latched
        # the flood did carry frames that passed CRC and counter (else it proves nothing),
        # each of them refused by its MAC
        assert lk.rig.rx_counts[0] - accepted_before > 50
        assert lk.rig.gate.rejected["auth"] > 50
        assert sum(lk.rig.gate.rejected.values()) > 1000
    finally:
        lk.close()


def test_flood_frame_mix_is_what_it_claims():
    # the generator's classes, so the flood test above is known to exercise each of them
    rng = random.Random(1)
    frames = [_random_frame(rng) for _ in range(4000)]
    kinds = {"ext": sum(m.is_extended_id for m in frames),
             "remote": sum(m.is_remote_frame for m in frames),
             "error": sum(m.is_error_frame for m in frames),
             "fd": sum(m.is_fd for m in frames)}
    assert all(v > 20 for v in kinds.values()), kinds
    ok = sum(1 for m in frames if m.arbitration_id == V.frame_id and len(m.data) == V.length
             and not m.is_extended_id and m.data[0] == protect(bytearray(m.data),
                                                               m.data[1] & 15,
                                                               V.data_ids)[0])
    assert ok > 100
