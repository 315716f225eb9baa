"""``ControllerNode``: the control loop's rig over any ``can.BusABC`` — the controller's
side of the bus (the rig's side is :class:`~.virtual_rig.VirtualRig`, or a real rig node).

Receive side: :class:`~pendhil.can.listener.RigListener` (classification, the newest
sample per frame, its sample time reconstructed from SampleTime, evidence over consecutive
frames); a python-can ``Notifier`` thread may run it (``threaded=True``). Without the
thread (the default, lock-step and the HIL runner's real time) :meth:`ControllerNode.read`
hands the bus's queue to the listener itself (``recv(0)`` until empty — one bounded pass
per cycle, never a spin); in real time the receive times then come from the frames' bus
timestamps (``bus_timestamps=True``).

Send side: :meth:`ControllerNode.write` sends exactly one valve frame per call, authenticated
(:class:`~pendhil.can.secoc.CommandSigner`: a ``FreshnessSync`` before the first frame and
in every :meth:`ControllerNode.restart`, then a truncated AES-CMAC in every ValveCmd), and advances
the alive counter there — the loop is the only source of commands, so when the controller
dies the frames stop and the rig's own command timeout takes the valve to neutral. No
``send_periodic`` anywhere.

Diagnostics in words (why stale, the heartbeat, an unconfirmed status):
:mod:`pendhil.can.diagnosis`.

Units: :meth:`read` returns SI (m, rad, N with F = A_p (p_A − p_B)); commands are volts
relative to the valve neutral (``voltage = 5 V + u``).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import can

from ..loop import Measurement
from ..plant import PendulumParams
from . import diagnosis
from .codec import role_signal
from .contract import (
    FAULT_SIGNALS,
    STATE_FAULT,
    VALVE_NEUTRAL,
    WireContract,
    load_contract,
    u_to_voltage,
)
from .e2e import FrameClass
from .listener import (
    CONFIRM_FRAMES,
    DRIFT,
    SAFETY_FAULTS,
    FrameStats,
    RigListener,
    Slot,
)
from .lockstep import await_rig_cycle, cycle_stamp_us
from .node import ARM_FRAMES, RESET_FRAMES
from .secoc import CommandSigner
from .sensor_decode import SensorDecoder

__all__ = ["CONFIRM_FRAMES", "DRIFT", "SAFETY_FAULTS", "CanRig", "ControllerNode", "FrameStats",
           "RigListener",
           "RigStatus", "Slot"]


@dataclass(frozen=True, slots=True)
class RigStatus:
    """The decoded RigStatus frame."""

    state: int
    faults: tuple[str, ...]
    valve_applied: float  # V, absolute
    cmd_errors: int
    t_rx: float


class ControllerNode:
    """``loop.Rig`` over a python-can bus: valve frames out, sensor frames in.

    ``clock`` is the session clock (s): wall time since start in real time, the virtual
    time in lock-step; receive times and ages are measured on it. ``max_age`` (s): a
    sensor frame older than this is stale and the measurement invalid (default 1.5
    cycles of the encoder frame). ``status_max_age``: a missing heartbeat beyond this is
    reported by :meth:`rig_fault` as ``"status-timeout"``. ``threaded``: receive in a
    python-can ``Notifier`` thread (real time) instead of draining in :meth:`read`;
    ``rt_priority`` > 0 asks SCHED_FIFO for that thread (ignored when not permitted).
    ``bus_timestamps``: receive times from the frames' own (wall-clock) timestamps — use
    it when draining in :meth:`read` on the wall clock, so ages stay true. ``key``: the
    16-byte AES-128 key the commands are authenticated with (the bus profile's key file,
    :mod:`pendhil.can.secoc`).

    Second sender: a frame of the valve's (or the sync's) ID that this controller did not
    send — on the bus it is received (``is_rx``), an echo of our own is not — is evidence
    of another node commanding the rig; :meth:`rig_fault` then reports
    ``"second-sender"`` (:meth:`second_sender` has the frame).
    """

    def __init__(self, bus: can.BusABC, *, contract: WireContract | None = None,
                 clock: Callable[[], float] | None = None, max_age: float | None = None,
                 status_max_age: float | None = None, params: PendulumParams | None = None,
                 threaded: bool = False, rt_priority: int = 0, settle: float = 0.0,
                 bus_timestamps: bool = False, key: bytes) -> None:
        self.bus = bus
        self.contract = contract or load_contract()
        if clock is None:
            t0 = time.perf_counter()

            def clock() -> float:
                return time.perf_counter() - t0
        self.clock = clock
        c = self.contract
        #: the sensor frames' decoder (staleness: ``max_age``; ``sample_ages`` of the last
        #: read; the signal indices, the valid position range)
        self.decoder = SensorDecoder(c, (params or PendulumParams()).A_p,
                                     max_age if max_age is not None
                                     else 1.5 * c.encoder.cycle_time)
        self.status_max_age = (status_max_age if status_max_age is not None
                               else 3.5 * c.status.cycle_time)
        self.listener = RigListener(c, clock)
        self.settle = settle
        #: frames are received by a python-can Notifier thread (else in read(), by the loop)
        self.threaded = threaded
        self.listener.rt_priority = rt_priority if threaded else 0
        self.listener.bus_timestamps = bus_timestamps
        self._enc_id = c.encoder.frame_id
        self._pres_id = c.pressure.frame_id
        self._stat_id = c.status.frame_id
        s = c.status.index
        self._is = (s["State"], tuple(s[n] for n in FAULT_SIGNALS), s["ValveApplied"],
                    s["CmdErrors"])
        self._valve_id = c.valve.frame_id
        self._sync_id = c.sync.frame_id
        self._signer = CommandSigner(key, c.valve, c.sync)
        self._pack_valve = c.valve.packer("Enable", "FaultReset", "Voltage",
                                          role_signal("ValveCmd", "mac"))
        self._vq = c.valve.signals[c.valve.index["Voltage"]].scale
        self.counter = 0
        self.safe_latched = False
        self.sent = 0
        self.send_errors = 0
        self.send_error_streak = 0
        self.last_send_error: BaseException | None = None
        self.t_send = math.nan
        self.u_applied = 0.0
        self.tx_log: deque[tuple[float, int, bytes, int]] = deque(maxlen=100_000)
        self._reset_next = False
        #: the rig node obeys ENABLE (its first ENABLE after power-up, or ARM_FRAMES in a
        #: row after a SAFE frame) — what :meth:`applied` reports
        self._rig_armed = True
        self._enable_run = 0
        self._status_after = -math.inf  # status frames received before this are ignored
        self._notifier: can.Notifier | None = None
        self._threaded = threaded
        #: lock-step against a rig in another process: (cycle k, a RigStatus due) whose
        #: frames :meth:`poll` awaits (:func:`pendhil.can.lockstep.await_rig_cycle`), set
        #: by the runner before each cycle; None: take what is queued (``settle``)
        self.expect: tuple[int, bool] | None = None
        #: the last lock-step wait timed out (the rig is silent): the next waits are short
        self.rig_silent = False
        #: lock-step waits that ran out (a live run between two processes has none)
        self.waits_expired = 0
        self.t_start = clock()
        if threaded:
            self._notifier = can.Notifier(bus, [self.listener], timeout=0.05)

    # ---- receive -------------------------------------------------------------------
    def poll(self, settle: float = 0.0) -> None:
        """Lock-step: hand every frame waiting on the bus to the listener. With ``settle``
        > 0 (an interface that delivers asynchronously, e.g. SocketCAN) first wait up to
        that long for a new Encoder and Pressure frame. Never spins: blocking waits only."""
        if self._threaded:
            return
        if self.expect is not None:  # lock-step against a rig in another process
            k, want_status = self.expect
            wait = settle if not self.rig_silent else min(settle, self.contract.encoder.cycle_time)
            self.rig_silent = not await_rig_cycle(
                self.bus, self.listener, self.contract,
                cycle_stamp_us(k, self.contract.encoder.cycle_time,
                               self.contract.stamp_wrap_counts), want_status, wait)
            self.waits_expired += self.rig_silent
            return
        lst = self.listener
        recv = self.bus.recv
        want = {self._enc_id, self._pres_id} if settle > 0 else set()
        deadline = time.perf_counter() + settle
        for _ in range(10_000):  # bounded: one pass over what is queued
            timeout = 0.0
            if want:
                timeout = max(0.0, deadline - time.perf_counter())
            try:
                msg = recv(timeout)
            except can.CanError as exc:
                lst.on_error(exc)
                break
            if msg is None:
                if want and timeout > 0:
                    continue
                break
            want.discard(msg.arbitration_id)
            lst.on_message_received(msg)

    def read(self) -> Measurement:
        """The newest sample in SI units; ``valid`` False when a sensor frame is stale
        (no valid frame received within ``max_age``, or its SampleTime shows the sample
        itself is older than that), a sensor flags itself invalid, or the encoder position
        is saturated (at, or within one count of, either end of the DBC's Position range:
        the slider may be anywhere beyond it). Never blocks longer
        than ``settle`` (lock-step on an asynchronous interface; 0 by default).

        Times (session clock, s): ``t`` is the time the rig sampled the encoder — its
        ``SampleTime`` reconstructed onto our clock (:attr:`Slot.t_sample`: the arrival
        time less how much longer than the link's usual transit the frame was on its way;
        the usual transit itself cannot be told from a clock offset without clock
        synchronisation, so it counts as zero) — and ``t_rx`` the arrival of the newest
        sensor frame used. Before the first encoder and pressure frames: ``t`` is the
        read time, ``t_rx`` NaN, ``valid`` False."""
        self.poll(self.settle)
        slots = self.listener.slots
        return self.decoder.decode(slots[self._enc_id], slots[self._pres_id], self.clock(),
                                   self.listener.stamp_wrap)

    def staleness(self) -> str:
        """Why the measurement is (or is not) stale, in words
        (:func:`pendhil.can.diagnosis.staleness`)."""
        return diagnosis.staleness(self)

    def status(self) -> RigStatus | None:
        """The newest rig status frame, None before the first one."""
        s = self.listener.slots[self._stat_id]
        if s is None or s.t_rx < self._status_after:
            return None
        v = s.values
        i_state, i_faults, i_applied, i_err = self._is
        faults = tuple(n for n, i in zip(FAULT_SIGNALS, i_faults, strict=True) if v[i])
        return RigStatus(int(v[i_state]), faults, v[i_applied], int(v[i_err]), s.t_rx)

    def rig_fault(self) -> str | None:
        """The reason the rig is unsafe to drive, or None: a safety fault bit or state
        FAULT reported by :data:`~pendhil.can.listener.CONFIRM_FRAMES` consecutive
        RigStatus frames (counters +1; one frame alone proves nothing — see
        :meth:`unconfirmed_status`), or a heartbeat older than ``status_max_age``
        (``"status-timeout"``), or valve frames this controller did not send
        (``"second-sender"``, :meth:`second_sender`)."""
        if self.listener.foreign:
            return "second-sender"
        st = self.status()
        now = self.clock()
        if st is None:
            return "status-timeout" if now - self.t_start > self.status_max_age else None
        if now - st.t_rx > self.status_max_age:
            return "status-timeout"
        if self.listener.status_run < CONFIRM_FRAMES:
            return None  # no fault reported, or by one frame only (unconfirmed_status)
        bad = [f for f in st.faults if f in SAFETY_FAULTS]
        if bad:
            return "rig-fault:" + "+".join(bad)
        if st.state == STATE_FAULT:
            return "rig-fault:state"
        return None

    def heartbeat_lost(self) -> bool:
        """No RigStatus within ``status_max_age`` (since the start, or since the last)."""
        st = self.status()
        last = self.t_start if st is None else st.t_rx
        return self.clock() - last > self.status_max_age

    def status_staleness(self) -> str:
        """How old the heartbeat is, in words (:func:`pendhil.can.diagnosis.status_staleness`)."""
        return diagnosis.status_staleness(self)

    def unconfirmed_status(self) -> str | None:
        """A RigStatus fault not yet confirmed, in words, or None
        (:func:`pendhil.can.diagnosis.unconfirmed_status`); a runner may log it as a
        warning — :meth:`rig_fault` does not report it until it is confirmed."""
        return diagnosis.unconfirmed_status(self)

    # ---- send ----------------------------------------------------------------------
    def write(self, u: float) -> None:
        """Send one valve frame: ENABLE with 5 V + u (clamped to 0 … 10 V), or SAFE
        (neutral, Enable = 0) after :meth:`safe` or for a non-finite u. Never raises: a
        send error is counted (``send_errors``, ``send_error_streak``)."""
        if self.safe_latched or not math.isfinite(u):
            enable, volts = 0, VALVE_NEUTRAL
        else:
            enable, volts = 1, u_to_voltage(u)
        reset = 1 if (self._reset_next and not enable) else 0
        self._reset_next = False
        signer = self._signer
        if signer.epoch is None:
            self._send_sync()
        data = signer.sign(self._pack_valve(self.counter, enable, reset, volts, 0))
        self.counter = signer.counter
        if not self._send(self._valve_id, data):
            self._enable_run = 0  # the rig sees a counter gap: its run starts again
            return
        # the rig node's arming rule (drivers/README.md): after a SAFE frame it obeys
        # ENABLE only from the ARM_FRAMES-th in a row on
        if enable:
            self._enable_run += 1
            if self._enable_run >= ARM_FRAMES:
                self._rig_armed = True
        else:
            self._enable_run = 0
            self._rig_armed = False
        t = self.clock()
        self.t_send = t
        self.sent += 1
        self.send_error_streak = 0
        self.u_applied = (round(volts / self._vq) * self._vq - VALVE_NEUTRAL
                          if enable and self._rig_armed else 0.0)
        if self.listener.keep_log:
            self.tx_log.append((t, self._valve_id, bytes(data), int(FrameClass.OK)))

    def _send(self, arbitration_id: int, data: bytes | bytearray) -> bool:
        """Send one frame (0.5 ms at most); False after a failed send, which is counted
        (``send_errors``, ``send_error_streak``, ``last_send_error``)."""
        msg = can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False)
        try:
            self.bus.send(msg, timeout=0.0005)
        except can.CanError as exc:
            self.send_errors += 1
            self.send_error_streak += 1
            self.last_send_error = exc
            return False
        return True

    def _send_sync(self) -> None:
        """A new freshness epoch (``FreshnessSync``): before the first command and in
        every restart. A failed send is counted like a valve frame's; the next
        :meth:`write` tries again."""
        data = self._signer.sync(self.counter)
        if not self._send(self._sync_id, data):
            self._signer.epoch = None
            return
        if self.listener.keep_log:
            self.tx_log.append((self.clock(), self._sync_id, bytes(data), int(FrameClass.OK)))

    def expect_arming(self) -> None:
        """The rig is SAFE (found so at the start): it obeys ENABLE only from the
        ARM_FRAMES-th in a row on, which :meth:`applied` reports from now on."""
        self._rig_armed = False
        self._enable_run = 0

    def rebase(self) -> None:
        """The session clock starts (again) now: forget the samples, heartbeats and
        transit baselines taken on the clock before (e.g. while the controller looked at
        an external rig's state before its first cycle)."""
        self.listener.forget()
        self.t_start = self.clock()
        self._status_after = -math.inf

    def second_sender(self) -> tuple[float, int, bytes] | None:
        """The first frame of our own IDs (valve, sync) this controller did not send:
        (receive time s, ID, data), or None."""
        f = self.listener.foreign
        return f[0] if f else None

    def applied(self) -> float:
        """The command the valve gets for the last frame sent (V relative to neutral,
        after clamping to the valve range and the frame's 200 µV quantisation; 0 for the
        first ARM_FRAMES − 1 ENABLE frames after a SAFE one, which the rig does not obey
        yet)."""
        return self.u_applied

    def safe(self) -> None:
        """Latch the safe state: from now on every :meth:`write` sends SAFE (neutral).
        Sends one SAFE frame at once unless already latched (one frame per cycle)."""
        if self.safe_latched:
            return
        self.safe_latched = True
        self.write(0.0)

    def restart(self) -> None:
        """Explicit restart after a fault cleared: the rig's FaultReset sequence —
        RESET_FRAMES SAFE frames, then one with FaultReset (a rising edge: clears the
        rig's latched faults) — E2E receivers resynchronised; ENABLE resumes with the next
        :meth:`write` (the rig obeys from the ARM_FRAMES-th on); the rig status is
        forgotten until the next heartbeat."""
        self.safe_latched = True
        self._send_sync()  # a new epoch: the rig's freshness and E2E state start again
        for _ in range(RESET_FRAMES):
            self.write(0.0)
        self._reset_next = True
        self.write(0.0)
        self.safe_latched = False
        for rx in self.listener.receivers.values():
            rx.resync()
        # the status seen so far, and any still on its way, predates the reset: take only
        # a heartbeat received 2 ms after it (the heartbeat timeout counts from now)
        self.poll()
        self.listener.slots[self._stat_id] = None
        self.t_start = self.clock()
        self._status_after = self.t_start + 0.002

    # ---- bookkeeping ---------------------------------------------------------------
    def drain_log(self) -> list[tuple[float, int, bytes, int, bool]]:
        """Frames since the last call as (t, id, data, cls, rx), in time order."""
        out: list[tuple[float, int, bytes, int, bool]] = []
        rx, tx = self.listener.log, self.tx_log
        while rx:
            t, i, d, c = rx.popleft()
            out.append((t, i, d, c, True))
        while tx:
            t, i, d, c = tx.popleft()
            out.append((t, i, d, c, False))
        out.sort(key=lambda r: r[0])
        return out

    def frame_counts(self) -> dict[str, Any]:
        """Frames per class (all received IDs), frames lost, sends and send errors."""
        d: dict[str, Any] = self.listener.counts()
        d["lost"] = self.listener.lost()
        d["late"] = self.listener.late
        d["sent"] = self.sent
        d["send_errors"] = self.send_errors
        d["bus_errors"] = self.listener.errors
        return d

    def close(self) -> None:
        """Stop the receive thread (the bus is the caller's to shut down)."""
        if self._notifier is not None:
            self._notifier.stop(timeout=1.0)
            self._notifier = None


#: deprecated: the name of :class:`ControllerNode` before it said which side it is on
#: (``pendhil.can.CanRig`` in older scripts); use ControllerNode
CanRig = ControllerNode
