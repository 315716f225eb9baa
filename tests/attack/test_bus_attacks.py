"""The bus attacks of issue 21, replayed against the authenticated commands.

Each attack was reproduced before the MAC existed (E2E only: any node can compute the
CRC from the public DBC): an idle rig obeyed one forged ENABLE at 10 V; six forged SAFE +
FaultReset + ENABLE cleared a FAULT and held 7.5 V; with strict INIT a replay of 1000
recorded valve frames armed the rig; a third client injecting the next counter at 9 V
during a lock-step run made the rig apply up to 4 V while ``hil`` reported BALANCED.
Here each is run against the real :class:`VirtualRig` (plant FMU behind it) and the real
controller, and the answer checked: refused, counted, the safe state, the evidence.

The attacker knows everything public — the DBC (CRC, data IDs, counters), every frame on
the bus — but not the key; its MAC bytes are its best guess (zeros, or the MAC of the
frame it copies).
"""

from __future__ import annotations

import uuid
from pathlib import Path

import can
import pytest

from helpers.cli import run_cli
from pendhil.can.contract import (
    STATE_ACTIVE,
    STATE_FAULT,
    STATE_INIT,
    STATE_SAFE,
    VALVE_NEUTRAL,
    load_contract,
)
from pendhil.can.e2e import protect
from pendhil.can.node import ARM_FRAMES, RESET_FRAMES
from pendhil.can.profiles import load_profile
from pendhil.can.secoc import CommandSigner, load_key, published_key_file
from pendhil.can.virtual_rig import VirtualRig
from pendhil.cosim.plant import FmuPlant
from pendhil.plant import PendulumParams

C = load_contract()
V = C.valve
KEY = load_key(published_key_file())


def forged(counter: int, enable: int, volts: float, reset: int = 0,
           mac: bytes = bytes(4)) -> bytearray:
    """What an attacker without the key sends: the DBC's layout, the right CRC for the
    counter, its guess for the MAC."""
    data = V.pack_values(counter, enable, reset, volts, 0)
    data[4:8] = mac
    return protect(data, counter, V.data_ids)


class Rig:
    """The rig node on a private virtual bus, a controller end and an attacker end."""

    def __init__(self, **options: bool) -> None:
        name = f"attack-{uuid.uuid4().hex[:8]}"
        self.node = can.Bus(interface="virtual", channel=name)
        self.ctrl = can.Bus(interface="virtual", channel=name)
        self.attacker = can.Bus(interface="virtual", channel=name)
        p = PendulumParams(friction="viscous")
        self.plant = FmuPlant(p)
        self.rig = VirtualRig(self.node, self.plant, params=p, key=KEY, **options)
        self.signer = CommandSigner(KEY, V, C.sync)
        self.rig.begin()

    def sync(self) -> None:
        self.ctrl.send(can.Message(arbitration_id=C.sync.frame_id,
                                   data=self.signer.sync(self.signer.counter),
                                   is_extended_id=False))

    def command(self, enable: int, volts: float = VALVE_NEUTRAL, reset: int = 0) -> None:
        """One genuine command (signed), then a node cycle."""
        data = self.signer.sign(V.pack_values(self.signer.counter, enable, reset, volts, 0))
        self.ctrl.send(can.Message(arbitration_id=V.frame_id, data=data, is_extended_id=False))
        self.rig.step()

    def inject(self, data: bytes | bytearray, fid: int | None = None) -> None:
        self.attacker.send(can.Message(arbitration_id=V.frame_id if fid is None else fid,
                                       data=data, is_extended_id=False))

    def close(self) -> None:
        self.plant.close()
        for b in (self.node, self.ctrl, self.attacker):
            b.shutdown()


@pytest.fixture
def lab():
    r = Rig()
    yield r
    r.close()


@pytest.mark.parametrize("synced", [False, True], ids=["no-controller", "controller-synced"])
def test_forged_enable_at_10_volts_on_an_idle_rig_in_init(lab, synced):
    if synced:  # a genuine controller has started its session but sent no command yet
        lab.sync()
    lab.rig.step()
    assert lab.rig.state == STATE_INIT
    lab.inject(forged(0, 1, 10.0))
    lab.rig.step()
    rig = lab.rig
    assert rig.valve == VALVE_NEUTRAL and rig.state != STATE_ACTIVE
    # refused, counted, latched with the evidence
    assert rig.state == STATE_FAULT and "CmdAuthError" in rig.latched
    refused = rig.summary()["cmd_auth_refused"]
    assert refused["no_sync" if not synced else "bad_mac"] == 1
    assert rig.gate.rejected["auth"] == 1
    t, fid, data, why = rig.evidence[0]
    assert fid == V.frame_id and data[2:4] == forged(0, 1, 10.0)[2:4]
    assert "FreshnessSync" in why if not synced else "MAC" in why
    for _ in range(50):  # and it stays neutral
        rig.step()
        assert rig.valve == VALVE_NEUTRAL


def test_six_forged_safe_then_fault_reset_then_enable_clear_nothing(lab):
    lab.sync()
    for _ in range(ARM_FRAMES):
        lab.command(1, 5.1)
    for _ in range(lab.rig.timeout_cycles + 1):
        lab.rig.step()  # the controller fell silent while ACTIVE: CmdTimeout
    assert lab.rig.state == STATE_FAULT and lab.rig.latched == {"CmdTimeout"}
    c = lab.signer.counter  # the counters the attacker sees continue from here
    seq = [forged((c + i) & 15, 0, VALVE_NEUTRAL) for i in range(6)]
    seq.append(forged((c + 6) & 15, 0, VALVE_NEUTRAL, reset=1))
    seq.append(forged((c + 7) & 15, 1, 7.5))
    for data in seq:
        lab.inject(data)
        lab.rig.step()
    rig = lab.rig
    for _ in range(500):  # 0.5 s: the valve never moves
        rig.step()
        assert rig.state == STATE_FAULT and rig.valve == VALVE_NEUTRAL
        lab.inject(forged(rig.gate.receiver.last_counter + 1 & 15, 1, 7.5))
    assert rig.resets == 0 and {"CmdTimeout", "CmdAuthError"} <= rig.latched
    assert rig.summary()["cmd_auth_refused"]["bad_mac"] >= 1
    # the genuine controller still can: the reset handshake with a new epoch
    lab.sync()
    for _ in range(RESET_FRAMES):
        lab.command(0)
    lab.command(0, reset=1)
    assert rig.state == STATE_SAFE and not rig.latched and rig.resets == 1


def _record_session(tmp_path: Path) -> Path:
    """A genuine 1.1 s lock-step session's bus, recorded by `pendhil hil --can-log` in its
    own process (an attacker's logger sees the same frames)."""
    log = tmp_path / "recorded.log"
    done = run_cli("hil", "--lockstep", "--duration", "1.1", "--out", str(tmp_path),
                   "--can-log", str(log), "--json")
    assert done.returncode in (0, 1), done.stderr
    assert log.is_file()
    return log


def test_replay_of_1000_recorded_valve_frames_with_strict_init(tmp_path):
    log = _record_session(tmp_path)
    frames = [m for m in can.LogReader(str(log))
              if m.arbitration_id in (V.frame_id, C.sync.frame_id)]
    syncs = [m for m in frames if m.arbitration_id == C.sync.frame_id]
    valves = [m for m in frames if m.arbitration_id == V.frame_id]
    assert len(syncs) == 1 and len(valves) >= 1000
    recorded_epoch = int.from_bytes(bytes(syncs[0].data[:4]), "little")
    lab = Rig(strict_init=True)  # a rig powered up after the recording
    try:
        rig = lab.rig
        assert rig.gate.verifier.floor > recorded_epoch
        for m in [syncs[0], *valves[:1000]]:  # the replay, sync first, one per cycle
            lab.inject(m.data, m.arbitration_id)
            rig.step()
            assert rig.state != STATE_ACTIVE and rig.valve == VALVE_NEUTRAL
        assert rig.state == STATE_FAULT and "CmdAuthError" in rig.latched
        refused = rig.summary()["cmd_auth_refused"]
        assert refused["stale_sync"] == 1  # the recorded epoch is older than the rig
        assert refused["no_sync"] >= 1
    finally:
        lab.close()


def test_replay_within_a_live_session_is_refused(lab):
    # the attacker records the genuine frames of this very session and plays them back
    lab.sync()
    sniffed = []
    for _ in range(17):  # more than 16: a recorded counter comes round again
        lab.command(1, 5.2)
        while (m := lab.attacker.recv(0)) is not None:
            sniffed.append(m)
    assert lab.rig.state == STATE_ACTIVE
    # a recorded frame with a counter that is next in line passes E2E, not the MAC
    old = next(m for m in sniffed if m.arbitration_id == V.frame_id
               and m.data[1] & 15 == lab.signer.counter)
    lab.inject(old.data)
    lab.rig.step()
    assert lab.rig.state == STATE_FAULT and "CmdAuthError" in lab.rig.latched
    assert lab.rig.valve == VALVE_NEUTRAL
    assert lab.rig.summary()["cmd_auth_refused"]["bad_mac"] == 1
    # a replayed sync (not newer than the last one) is refused too
    sync = next(m for m in sniffed if m.arbitration_id == C.sync.frame_id)
    lab.inject(sync.data, C.sync.frame_id)
    lab.rig.step()
    assert lab.rig.summary()["cmd_auth_refused"]["stale_sync"] == 1


def _lockstep_runner(scenario: str = "default"):
    from pendhil.hil.runner import HilRunner, LinkConfig
    from pendhil.loop import ControlLoop
    from pendhil.scenario import build_run, load_scenario

    sc = load_scenario(scenario)
    built = build_run(sc, sc.runs[0], ts=V.cycle_time, over_can=True)
    run = built.run
    from pendhil.cosim.plant import STATES

    return HilRunner(load_profile("virtual"),
                     lambda rig: ControlLoop(rig, built.block, built.estimator),
                     make_plant=lambda: FmuPlant(run.plant, None,
                                                 dict(zip(STATES, run.x0, strict=True))),
                     params=run.plant, link=LinkConfig(lockstep=True),
                     metrics_options=built.metrics)


def test_third_client_injecting_the_next_counter_at_9_volts_in_a_lockstep_run(tmp_path):
    from pendhil.log import Recorder, open_session

    runner = _lockstep_runner()
    rec = Recorder.create(tmp_path, scenario="attack", metadata={}, clock="virtual")
    runner.attach(rec)
    attacker = can.Bus(interface="virtual", channel=runner.buses.control.channel_id)
    seen: dict[str, int] = {"last": -1, "sent": 0}
    applied: list[tuple[float, float]] = []  # (rig time, valve V) after every cycle
    vrig = runner.vrig
    assert vrig is not None

    def inject() -> None:  # after every rig cycle: sniff, then the next counter at 9 V
        while (m := attacker.recv(0)) is not None:
            if m.arbitration_id == V.frame_id:
                seen["last"] = m.data[1] & 15
        applied.append((vrig.time, vrig.valve))
        if vrig.time >= 1.0 and seen["last"] >= 0:
            attacker.send(can.Message(arbitration_id=V.frame_id,
                                      data=forged((seen["last"] + 1) & 15, 1, 9.0),
                                      is_extended_id=False))
            seen["sent"] += 1

    vrig.on_cycle = inject
    try:
        result = runner.run(3.0)
        d = result.to_dict()
        rig = vrig.summary()
    finally:
        runner.close()
        attacker.shutdown()
    path = rec.close(status="ok")
    assert seen["sent"] > 100
    assert not d["balanced"]  # never BALANCED with a foreign sender on the bus
    reasons = [ev["reason"] for ev in d["safety_events"]]
    assert reasons and reasons[0] in ("second-sender", "rig-fault"), reasons
    ev = d["safety_events"][0]
    assert 1.0 <= ev["t"] <= 1.01, ev
    if ev["reason"] == "second-sender":
        assert "did not send" in ev["message"] and "data" in ev["message"]
    assert d["safe_state_reached_s"] is not None and d["safe_state_reached_s"] <= 1.01
    # the rig: refused, counted, latched with the evidence; the valve never got 9 V and
    # is neutral from the first foreign frame's cycle on
    assert "CmdAuthError" in rig["faults"] and rig["cmd_auth_refused"]["bad_mac"] >= 1
    assert rig["evidence"] and rig["evidence"][0]["id"] == V.frame_id
    assert all(v < 9.0 for _, v in applied)
    assert all(v == VALVE_NEUTRAL for t, v in applied if t >= 1.0025)
    # both ends' evidence is in the session: the controller's trip with the foreign frame,
    # the rig's refusal with its frame
    events = [(e["name"], e["message"]) for e in open_session(path).events()]
    assert any(n == f"safety.{ev['reason']}" for n, _ in events)
    evidence = [m for n, m in events if n == "rig.evidence"]
    assert evidence and "MAC" in evidence[0] and "data " in evidence[0], evidence
    # the second stream then also emptied the rig's command budget: SecondSender
    assert any("more valve commands than one per rig cycle" in m for m in evidence)
    assert rig["valve_applied"] == VALVE_NEUTRAL


def test_a_second_controller_with_the_key_ends_both_in_the_safe_state():
    # not an attacker: a second `pendhil hil` started against the same rig by mistake. It
    # has the key, so its frames authenticate — the second-sender checks catch it: its
    # sync moves the epoch on (the first controller's frames then fail the MAC) and the
    # first controller sees valve frames it did not send.
    from pendhil.can.controller_node import ControllerNode

    runner = _lockstep_runner()
    intruder_bus = can.Bus(interface="virtual", channel=runner.buses.control.channel_id)
    intruder = ControllerNode(intruder_bus, key=KEY)
    vrig = runner.vrig
    assert vrig is not None

    def second() -> None:
        if vrig.time >= 0.5:
            intruder.write(0.3)

    vrig.on_cycle = second
    try:
        d = runner.run(1.0).to_dict()
        rig = vrig.summary()
    finally:
        runner.close()
        intruder.close()
        intruder_bus.shutdown()
    assert not d["balanced"]
    assert d["safety_events"][0]["reason"] in ("second-sender", "rig-fault")
    assert {"CmdAuthError", "SecondSender"} & set(rig["faults"])
    assert rig["valve_applied"] == VALVE_NEUTRAL


def test_the_rig_sees_more_commands_than_one_per_period():
    # a sender with the key and an exact copy of the genuine stream would pass E2E and the
    # MAC once each; the node's budget of one command per cycle catches the surplus
    lab = Rig()
    try:
        lab.sync()
        for _ in range(ARM_FRAMES):
            lab.command(1, 5.1)
        copy = CommandSigner(KEY, V, C.sync)
        copy.epoch, copy.m = lab.signer.epoch, lab.signer.m
        for _ in range(60):  # two keyed streams: each cycle one genuine, one copy-signed
            data = copy.sign(V.pack_values(copy.counter, 1, 0, 6.0, 0))
            lab.inject(data)
            lab.command(1, 5.1)
            if "SecondSender" in lab.rig.latched:
                break
        assert "SecondSender" in lab.rig.latched and lab.rig.valve == VALVE_NEUTRAL
        why = lab.rig.evidence[-1][3]
        assert "more valve commands than one per rig cycle" in why or "MAC" in why
    finally:
        lab.close()


def test_frames_of_the_rigs_own_ids_from_another_sender_latch_second_sender(lab):
    enc = C.encoder
    lab.inject(enc.pack_values(0, 1, 1, 0.0, 0.0, 0.0), enc.frame_id)
    lab.rig.step()
    assert "SecondSender" in lab.rig.latched and lab.rig.state == STATE_FAULT
