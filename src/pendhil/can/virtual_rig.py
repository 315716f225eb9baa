"""``VirtualRig``: the rig's microcontroller node in software, the plant FMU behind the bus.

Per rig cycle (1 ms, the encoder frame's cycle time in the DBC) the node does what the
firmware of a real rig does:

1. take every frame waiting on its bus through the command gate
   (:class:`~pendhil.can.node.CommandGate`: frame type, E2E, DBC ranges, runs of valid
   commands); keep the newest valid command;
2. decide the valve by the node's state machine (:meth:`_decide_valve`, drivers/README.md
   "The rig node's state machine"): the command's voltage in ACTIVE, else neutral 5 V.
   No valid command for more than ``cmd_timeout`` worth of the node's own cycles
   (:data:`CMD_TIMEOUT`, 20 ms = 20 cycles; cycles it ran, not wall time) → CmdTimeout
   latched until the FaultReset sequence;
3. step the plant (:class:`pendhil.cosim.FmuPlant`) one cycle with that input;
4. sample the sensors as the real ones would — quantised to the resolution on the wire
   (10 µm, 2π/40000 rad, 20 Pa; :meth:`SensorModel.sample`) — and send Encoder and
   Pressure; every 10th cycle, and at once when a fault latches, RigStatus with the
   faults (end stops, over-pressure, command timeout, E2E errors).

Timing modes: :meth:`step` for **lock-step** (deterministic, the caller advances the rig
once per loop tick) and :attr:`VirtualRig.realtime` for **real time**
(:class:`~.rig_thread.RigThread`: a thread on the wall clock, two phases per cycle,
catching up missed periods; an exception ends the thread and is kept in its ``failure``
with its traceback).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

import can

from ..plant import PendulumParams
from .codec import role_signal
from .contract import (
    FAULT_SIGNALS,
    STATE_ACTIVE,
    STATE_FAULT,
    STATE_INIT,
    STATE_SAFE,
    VALVE_NEUTRAL,
    WireContract,
    load_contract,
)
from .e2e import FrameClass
from .node import ARM_FRAMES, RESET_FRAMES, CommandGate, frame_type_reject
from .rig_thread import RigThread
from .secoc import CommandVerifier
from .sensors import Plant, SensorModel

logger = logging.getLogger(__name__)

#: The rig's own command timeout (s): no valid ValveCmd for longer than this → valve
#: neutral, CmdTimeout latched. Counted in rig cycles (``round(CMD_TIMEOUT / dt)``). Why
#: 20 ms: drivers/README.md ("Own command timeout").
CMD_TIMEOUT = 0.020
#: Second-sender check: valve frames beyond one per node cycle the node tolerates in a
#: burst (a token bucket: one token per cycle run, at most this many saved). A link
#: between processes (the remote bridge on a loaded host) delivers a controller's frames
#: in bursts after a stall of its own; a stall longer than the command timeout (20
#: cycles) has latched CmdTimeout anyway, so 25 tolerates every burst a live link gives
#: and still catches a second stream within 25 ms. A frame that finds the bucket empty
#: latches SecondSender.
CMD_BURST = 25


class VirtualRig:
    """The rig node on ``bus`` driving ``plant``; see the module doc.

    ``cmd_timeout`` (s): the rig's own command timeout, counted in its cycles (see the
    module doc). ``p_over`` (Pa): a chamber pressure above it latches OverPressure
    (default 1.05 p_s).
    ``end_margin`` (m): EndStopNeg/Pos when |x| ≥ stroke − end_margin.
    ``disturbance(t) -> (F_dist, tau_dist)``: optional plant disturbance on the rig's time.
    ``arm_frames`` / ``reset_frames``: the runs of valid commands that leave SAFE and
    that must precede a FaultReset edge (:mod:`pendhil.can.node`). ``strict_init``: also
    the first ENABLE after power-up (INIT) needs ``arm_frames`` (default False: INIT
    obeys the first valid ENABLE, so a session's first command acts in its first cycle).
    ``key``: the 16-byte AES-128 key of the authenticated commands
    (:mod:`pendhil.can.secoc`; from the bus profile's key file); ``epoch_floor``: the
    lowest freshness epoch accepted (default: the wall clock's tick at construction —
    the node's power-up).
    """

    def __init__(self, bus: can.BusABC, plant: Plant, *, contract: WireContract | None = None,
                 params: PendulumParams | None = None, cmd_timeout: float = CMD_TIMEOUT,
                 p_over: float | None = None, end_margin: float = 0.002,
                 disturbance: Callable[[float], tuple[float, float]] | None = None,
                 arm_frames: int = ARM_FRAMES, reset_frames: int = RESET_FRAMES,
                 strict_init: bool = False, key: bytes, epoch_floor: int | None = None
                 ) -> None:
        self.bus = bus
        self.plant = plant
        self.contract = c = contract or load_contract()
        self.params = params or PendulumParams()
        self.dt = c.encoder.cycle_time
        self.status_every = max(1, round(c.status.cycle_time / self.dt))
        self.cmd_timeout = cmd_timeout
        #: the timeout in rig cycles: CmdTimeout once more cycles than this ran without one
        self.timeout_cycles = max(1, round(cmd_timeout / self.dt))
        #: rig cycles run in a row without a new valid command (since the first one)
        self.missed_cmd_cycles = 0
        self._got_cmd = False  # a valid command arrived in this cycle's receive
        self.p_over = p_over if p_over is not None else 1.05 * self.params.p_s
        self.end_margin = end_margin
        self.disturbance = disturbance
        self.sensors = SensorModel(c, self.params)
        #: the node's command gate: frame types, E2E, DBC ranges, arming and reset runs
        self.gate = CommandGate(c.valve, CommandVerifier(key, c.valve, c.sync, epoch_floor),
                                arm_frames, reset_frames)
        self._sync_id = c.sync.frame_id
        #: second-sender check (:data:`CMD_BURST`): tokens left, the last valve payload
        #: (an exact duplicate — a link repeating a frame — is no second sender) and the
        #: evidence that latched SecondSender / CmdAuthError: (rig time s, ID, data, why)
        self._cmd_tokens = float(CMD_BURST)
        self._last_valve = b""
        self.evidence: list[tuple[float, int, bytes, str]] = []
        self.strict_init = strict_init
        self._armed = False
        self._valve_id = c.valve.frame_id
        # the frames' encoders, by signal name (the order of the calls below)
        self._pack_enc = c.encoder.packer("PositionValid", "AngleValid", "Position", "Angle",
                                          role_signal("Encoder", "stamp"))
        self._pack_pres = c.pressure.packer("PressureAValid", "PressureBValid", "SupplyValid",
                                            "PressureA", "PressureB", "Supply",
                                            role_signal("Pressure", "stamp"))
        self._pack_stat = c.status.packer("State", *FAULT_SIGNALS, "ValveApplied",
                                          "CmdErrors", "Uptime")
        # the pressure frame's SampleTime: the high byte of the encoder's µs stamp
        self._q_pstamp = c.pressure.signals[c.pressure.roles["stamp"]].scale
        self._stamp_counts = c.stamp_wrap_counts  # the Encoder SampleTime wraps (DBC)
        self._ids = (c.encoder.frame_id, c.pressure.frame_id, c.status.frame_id)
        self._counters = [0, 0, 0]
        self._status_slot = -1  # cycles // status_every of the last RigStatus sent
        self.time = 0.0  # rig time, s (advances dt per cycle)
        self.cycles = 0
        self.state = STATE_INIT
        self.latched: set[str] = set()
        self._reported: set[str] = set()  # latched faults already sent in a status frame
        self.conditions: set[str] = set()
        self.cmd_voltage = VALVE_NEUTRAL
        self.cmd_enable = False
        self.t_last_cmd: float | None = None
        self.t_timeout: float | None = None  # rig time the command timeout latched
        self.cmd_errors = 0
        self.e2e_error_cycle = False
        self.valve = VALVE_NEUTRAL  # applied, V absolute
        self.outputs: tuple[float, ...] = tuple(plant.outputs())
        self.sent = 0
        self.send_errors = 0
        self.rx_counts = self.gate.receiver.counts
        self.resets = 0  # FaultReset edges that cleared latched faults
        self.receive_errors = 0
        self.last_receive_error: BaseException | None = None
        self.last_send_error: BaseException | None = None
        #: (rig time s, ID, data, rx, class) of every frame received and sent, when a
        #: list (a rig process's own session log drains it); None: not logged
        self.frame_log: list[tuple[float, int, bytes, bool, int]] | None = None
        #: rig time (s) of the first valid command (None before it)
        self.t_first_cmd: float | None = None
        #: hold the plant at its initial state until the first valid command (a rig of
        #: its own, started before its controller: the pendulum is held upright until
        #: the controller takes over); the node's clock runs on
        self.hold_until_command = False
        #: called at the end of every node cycle (both modes; in real time in its thread)
        self.on_cycle: Callable[[], object] | None = None
        #: the real-time cycles (:class:`~.rig_thread.RigThread`: start, stop, lateness
        #: — with ``hold_until_command`` counted from the first command on — and failure)
        self.realtime: RigThread[list[tuple[int, bytearray]]] = RigThread(self)

    # ---- one cycle -------------------------------------------------------------------
    def _receive(self, settle: float = 0.0) -> None:
        """Take every frame waiting on the bus through the command gate
        (:class:`~pendhil.can.node.CommandGate`); keep the newest valid command. A bus
        error ends the pass and is counted (``receive_errors``) and logged, never lost."""
        timeout = settle  # lock-step on an asynchronous interface: wait for the command
        for _ in range(1000):
            try:
                msg = self.bus.recv(timeout)
                timeout = 0.0
            except can.CanError as exc:
                self.receive_error(exc)
                break
            if msg is None:
                break
            self.take(msg)

    def receive_error(self, exc: can.CanError) -> None:
        """A receive on the rig's bus failed (here or in a caller that receives for the
        rig, :func:`await_command`, the rig node): counted and kept, never lost."""
        self.receive_errors += 1
        self.last_receive_error = exc
        log = logger.warning if self.receive_errors == 1 else logger.debug
        log("virtual rig: receive error %d: %s", self.receive_errors, exc)

    def take(self, msg: can.Message) -> None:
        """One received frame through the command gate (the newest valid command is kept
        for this cycle's decision); logged in :attr:`frame_log` when that is a list, with
        the class the gate's E2E check gave a valve frame (UNKNOWN_ID: not for this node)."""
        cls = self._gate_frame(msg)
        if self.frame_log is not None:
            self.frame_log.append((self.time, msg.arbitration_id, bytes(msg.data), True,
                                   int(cls)))

    def _latch(self, fault: str, msg: can.Message, why: str) -> None:
        """Latch a bus-trust fault (CmdAuthError, SecondSender) with its evidence."""
        if fault not in self.latched:
            self.evidence.append((self.time, msg.arbitration_id, bytes(msg.data), why))
            logger.warning("virtual rig: %s at rig time %.3f s: %s (ID 0x%03X, data %s)",
                           fault, self.time, why, msg.arbitration_id, bytes(msg.data).hex())
        self.latched.add(fault)
        self.cmd_enable = False

    def _gate_frame(self, msg: can.Message) -> FrameClass:
        gate = self.gate
        kind = frame_type_reject(msg)
        fid = msg.arbitration_id
        valve = fid == self._valve_id
        if kind is not None:  # never a DBC frame, whatever its ID says
            if valve:
                gate.refuse(kind)  # and the valve's run of commands is broken
            else:
                gate.rejected[kind] += 1
            return FrameClass.UNKNOWN_ID
        if fid in self._ids and msg.is_rx:  # our own IDs, not sent by us: a second sender
            self._latch("SecondSender", msg, "a frame of the rig's own ID that the rig did "
                        "not send")
            return FrameClass.UNKNOWN_ID
        if fid == self._sync_id:
            if gate.offer_sync(msg.data):
                return FrameClass.OK
            self.cmd_errors = gate.errors
            gate.auth_error = False
            self._latch("CmdAuthError", msg,
                        f"FreshnessSync refused: {gate.verifier.last_refusal_text()}")
            return FrameClass.AUTH_ERROR
        if not valve:
            return FrameClass.UNKNOWN_ID  # other nodes' frames (ours are not echoed)
        data = bytes(msg.data)
        if len(data) == self.contract.valve.length and data != self._last_valve:
            self._last_valve = data
            self._cmd_tokens -= 1.0
            if self._cmd_tokens < 0.0:
                self._cmd_tokens = 0.0
                self._latch("SecondSender", msg, "more valve commands than one per rig "
                            f"cycle (beyond a burst of {CMD_BURST})")
        cmd = gate.offer(msg.data)
        self.cmd_errors = gate.errors
        if gate.auth_error:
            gate.auth_error = False
            self._latch("CmdAuthError", msg,
                        f"ValveCmd refused: {gate.verifier.last_refusal_text()}")
        if gate.e2e_error:
            self.e2e_error_cycle = True
            gate.e2e_error = False
        if cmd is None:
            return gate.last_class
        self.t_last_cmd = self.time
        if self.t_first_cmd is None:
            self.t_first_cmd = self.time
            if self.hold_until_command:  # the wait for the controller is not lateness
                self.realtime.forget_lateness()
        self._got_cmd = True
        if gate.reset_edge and self.valve == VALVE_NEUTRAL and \
                self.state in (STATE_FAULT, STATE_SAFE):
            self.latched.clear()
            self.resets += 1
        self.cmd_enable, self.cmd_voltage = cmd.enable, cmd.volts
        self._armed = gate.armed
        return gate.last_class

    def _decide_valve(self) -> None:
        """The node's state machine (drivers/README.md): FAULT while a fault is latched;
        INIT until the first valid command; ACTIVE from INIT on the first valid ENABLE
        command (``strict_init`` False) and from SAFE only after :data:`ARM_FRAMES` valid
        ENABLE commands in a row; SAFE otherwise. The valve gets the command's voltage in
        ACTIVE only, else the neutral 5 V."""
        # the timeout counts this node's cycles without a new command (one per receive),
        # never the periods a stalled thread catches up on afterwards
        if self._got_cmd:
            self.missed_cmd_cycles = 0
        elif self.t_last_cmd is not None:
            self.missed_cmd_cycles += 1
        self._got_cmd = False
        # only while it obeys ENABLE: a controller that said SAFE and left is no fault
        if self.t_last_cmd is not None and self.cmd_enable and \
                self.missed_cmd_cycles > self.timeout_cycles:
            if "CmdTimeout" not in self.latched:
                self.t_timeout = self.time
            self.latched.add("CmdTimeout")
            self.cmd_enable = False
        prev = self.state
        if self.latched:
            self.state = STATE_FAULT
        elif self.t_last_cmd is None:
            self.state = STATE_INIT
        elif self.cmd_enable and (prev == STATE_ACTIVE or self._armed or
                                  (prev == STATE_INIT and not self.strict_init)):
            self.state = STATE_ACTIVE
        else:
            self.state = STATE_SAFE
        self.valve = self.cmd_voltage if self.state == STATE_ACTIVE else VALVE_NEUTRAL

    def _sample(self) -> list[tuple[int, bytearray]]:
        """Sample the sensors of the current plant state and pack this cycle's frames:
        (frame index, payload) for Encoder, Pressure and — every 10th cycle or when a
        fault latched — RigStatus. Counters advance here, in sending order."""
        out = self.outputs
        x, th, pa, pb, ps = self.sensors.counts(out)
        cond = set()
        limit = self.params.stroke - self.end_margin
        if out[0] <= -limit:
            cond.add("EndStopNeg")
        if out[0] >= limit:
            cond.add("EndStopPos")
        if out[6] > self.p_over or out[7] > self.p_over:
            self.latched.add("OverPressure")
        if not all(math.isfinite(v) for v in out[:8]):
            self.latched.add("SensorFault")
        self.conditions = cond
        stamp_us = round(self.time * 1e6) % self._stamp_counts
        c = self._counters
        frames = [(0, self._pack_enc(c[0], 1, 1, x, th, stamp_us * 1e-6)),
                  (1, self._pack_pres(c[1], 1, 1, 1, pa, pb, ps,
                                      (stamp_us >> 8) * self._q_pstamp))]
        c[0] = (c[0] + 1) & 0x0F
        c[1] = (c[1] + 1) & 0x0F
        # cyclic every 10 ms, and at once when a fault latches (cyclic and spontaneous)
        new_fault = bool(self.latched - self._reported)
        # the heartbeat's slot: a thread that caught up several periods at once crossed
        # a 10-cycle boundary without landing on it — the status is due all the same
        slot = self.cycles // self.status_every
        if slot != self._status_slot or new_fault:
            self._status_slot = slot
            frames.append(self._status_frame())
        return frames

    def _status_frame(self) -> tuple[int, bytearray]:
        """This cycle's RigStatus (state, faults, valve, errors, uptime); its counter
        advances."""
        c = self._counters
        self._reported = set(self.latched)
        faults = self.conditions | self.latched
        if self.e2e_error_cycle:
            faults.add("CmdE2EError")
        bits = [1 if n in faults else 0 for n in FAULT_SIGNALS]
        frame = (2, self._pack_stat(c[2], self.state, *bits, self.valve,
                                    min(self.cmd_errors, 255), (self.time % 655.36)))
        c[2] = (c[2] + 1) & 0x0F
        self.e2e_error_cycle = False
        return frame

    def shut_down(self) -> None:
        """The node's last act (a rig process told to end): valve neutral, state SAFE
        (FAULT while a fault is latched), and one final RigStatus saying so."""
        self.cmd_enable = False
        self.valve = VALVE_NEUTRAL
        self.state = STATE_FAULT if self.latched else STATE_SAFE
        self.send_frames([self._status_frame()])

    def send_frames(self, frames: list[tuple[int, bytearray]]) -> None:
        """Send packed frames ((frame index, payload) of :meth:`compute`); a send error
        is counted (``send_errors``) and logged, never raised."""
        ids = self._ids
        send = self.bus.send
        for k, data in frames:
            msg = can.Message(arbitration_id=ids[k], data=data, is_extended_id=False)
            if self.frame_log is not None:
                self.frame_log.append((self.time, ids[k], bytes(data), False, 0))
            try:
                send(msg, timeout=0.0005)
                self.sent += 1
            except can.CanError as exc:
                self.send_errors += 1
                self.last_send_error = exc
                log = logger.warning if self.send_errors == 1 else logger.debug
                log("virtual rig: send error %d: %s", self.send_errors, exc)


    def begin(self) -> None:
        """Send the first sample (state at rig time 0) before the first command, with a
        RigStatus every time (a rig process repeats it for a controller that starts
        later: that controller's first cycle awaits the status of rig cycle 0)."""
        self._status_slot = -1
        self._decide_valve()
        self.send_frames(self._sample())

    def step(self, settle: float = 0.0, periods: int = 1) -> None:
        """One rig cycle (lock-step): receive commands (waiting up to ``settle`` s for
        the first frame on an asynchronous interface), decide the valve, advance the
        plant by ``periods`` cycles (> 1: what the real-time thread does after it was
        stalled — the plant catches up with the held valve, the node ran one cycle),
        sample and send. Guarantees the feedback of the command received in this call is
        on the bus when it returns."""
        self.send_frames(self.compute(settle, periods))

    def compute(self, settle: float = 0.0, periods: int = 1) -> list[tuple[int, bytearray]]:
        """The work of one node cycle: receive, decide the valve (the command timeout
        counts this one cycle), advance the plant ``periods`` cycles, sample and pack."""
        # one token per period this cycle covers (a stalled thread's backlog included),
        # at most CMD_BURST saved for the next
        self._cmd_tokens += max(1, periods)
        self._receive(settle)
        self._cmd_tokens = min(float(CMD_BURST), self._cmd_tokens)
        self._decide_valve()
        for _ in range(max(1, periods)):
            self._advance()
        frames = self._sample()
        if self.on_cycle is not None:
            self.on_cycle()
        return frames

    def _advance(self) -> None:
        if self.hold_until_command and self.t_first_cmd is None:
            # the pendulum is held at its initial state until a controller takes over
            self.time = (self.cycles + 1) * self.dt
            self.cycles += 1
            return
        u = self.valve - VALVE_NEUTRAL
        if self.disturbance is not None:
            fd, td = self.disturbance(self.time)
            self.plant.set_input(u, fd, td)
        else:
            self.plant.set_input(u)
        self.plant.step(self.dt)
        self.time = (self.cycles + 1) * self.dt
        self.cycles += 1
        self.outputs = tuple(self.plant.outputs())

    def summary(self) -> dict[str, Any]:
        """Rig-side counters: cycles, command classes, state, faults."""
        return {"cycles": self.cycles, "state": self.state, "faults": sorted(self.latched |
                                                                              self.conditions),
                "valve_applied": self.valve, "last_command_s": self.t_last_cmd,
                "cmd_timeout_s": self.t_timeout,
                "cmd_frames": {c.name.lower(): self.rx_counts[c] for c in FrameClass},
                "cmd_errors": self.cmd_errors, "cmd_rejected": dict(self.gate.rejected),
                "cmd_auth_refused": dict(self.gate.verifier.refused),
                "freshness_syncs": self.gate.verifier.syncs,
                "evidence": [{"t": t, "id": i, "data": d.hex(), "why": w}
                             for t, i, d, w in self.evidence],
                "fault_resets": self.resets, "receive_errors": self.receive_errors,
                "sent": self.sent, "send_errors": self.send_errors,
                "failure": None if self.realtime.failure is None
                else self.realtime.failure.message}

