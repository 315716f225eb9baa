"""``pendhil rig``: the virtual rig node in its own process, the plant FMU behind the bus.

Exactly the :class:`~pendhil.can.virtual_rig.VirtualRig` of an in-process session —
protocol, state machine, quantisation, timeouts — driven by its own process on a bus that
crosses processes (SocketCAN ``vcan0``, the ``remote`` websocket bridge, an adapter), so
the controller (``pendhil hil --rig external``) meets it as it would a real node.

Two modes:

* **real time** — the node's 1 ms cycle on its own wall clock (the VirtualRig's thread),
  unsynchronised with the controller, as a real node's timer interrupt is. The pendulum
  is held at its initial state until the first valid command (an operator holds it
  upright until the controller takes over); the session's time — of the records and the
  scenario's disturbances — is counted from that command;
* **lock-step** — one node cycle per valve command received: the node waits up to
  ``lockstep_wait`` s for the next command, then receives, decides, steps the plant once,
  samples and sends. Until the first command it repeats its power-up sample every
  :data:`RESEND_INIT` s (a controller that starts later still gets the sample of rig time
  0). When no command comes within ``lockstep_wait`` the controller is taken as silent: the
  node runs its cycles on its own clock (one per 1 ms), so its command timeout
  (20 cycles) latches CmdTimeout — FAULT, valve neutral — as in real time.

Every state change is reported through ``say`` (one line each) and recorded. On
:meth:`RigNode.request_stop` (the command's SIGINT/SIGTERM handler) the node ends cleanly:
valve neutral, a final RigStatus, the session closed. The session (rig-side view: the
commands received with their class, every frame sent, the plant state, the valve) is named
``rig-<scenario>`` and compares with the controller's (``pendhil analyze A --compare B``).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from ..can.contract import STATE_ACTIVE, VALVE_NEUTRAL, load_contract
from ..can.profiles import BusProfile, load_profile
from ..can.virtual_rig import CMD_TIMEOUT, VirtualRig
from ..cosim.plant import STATES, FmuPlant
from ..log import Recorder
from ..loop import FLAG_SAFE
from ..scenario import BuiltRun, build_run, load_scenario
from .session import HilError, check_run_fits_wire, hil_metadata, pick_run
from .timing import realtime_restore, realtime_setup, thread_setup

#: lock-step, before the first command: the power-up sample is sent again this often (s)
RESEND_INIT = 0.2
#: real time: the node thread's SCHED_FIFO priority (when permitted; the loop's default
#: is 50) and the scheduler slice it asks for (ns)
RT_PRIORITY = 49
SLICE_NS = 100_000
#: lock-step: how long (s) the node waits for the next command before it takes the
#: controller as silent (its default; the VM of the vcan tier may need more)
LOCKSTEP_WAIT = 1.0


@dataclass
class RigNodeConfig:
    """Everything ``pendhil rig`` takes; ``duration`` in s of rig time (None: until
    stopped)."""

    #: a shipped profile's name, a .toml file, or a resolved :class:`BusProfile`
    profile: str | Path | BusProfile = "remote"
    scenario: str | Path | None = None
    run: str | None = None
    lockstep: bool = False
    duration: float | None = None
    out: str | Path | None = None
    record: bool = True
    fmu: str | Path | None = None
    cmd_timeout: float = CMD_TIMEOUT
    lockstep_wait: float = LOCKSTEP_WAIT
    strict_init: bool = False
    #: also write every frame, live, to this file (python-can's writer for its suffix)
    can_log: str | Path | None = None


def await_command(rig: VirtualRig, wait: float) -> bool:
    """Take frames from ``rig``'s bus into its gate until one with the valve's ID arrived
    (True) or ``wait`` s passed (False). Blocking receives only."""
    deadline = time.perf_counter() + wait
    valve_id = rig.contract.valve.frame_id
    while True:
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            return False
        try:
            msg = rig.bus.recv(remaining)
        except can.CanError as exc:
            rig.receive_error(exc)
            return False
        if msg is None:
            return False
        rig.take(msg)
        if msg.arbitration_id == valve_id:
            return True


class RigNode:
    """One rig process's session (see the module doc); :meth:`run` once."""

    def __init__(self, cfg: RigNodeConfig, say: Callable[[str], object] = lambda s: None
                 ) -> None:
        self.cfg = cfg
        self.say = say
        self.profile: BusProfile = (cfg.profile if isinstance(cfg.profile, BusProfile)
                                    else load_profile(cfg.profile))
        if self.profile.interface == "virtual":
            raise HilError(
                f"profile {self.profile.name!r} is python-can's in-process virtual bus: a rig "
                "in its own process needs a bus between processes — vcan0 (SocketCAN) or "
                "remote (python-can-remote), or a CAN adapter")
        if not (cfg.lockstep_wait > 0 and math.isfinite(cfg.lockstep_wait)):
            raise HilError(f"the lock-step wait must be > 0 s, got {cfg.lockstep_wait!r}")
        if cfg.duration is not None and not (cfg.duration > 0 and math.isfinite(cfg.duration)):
            raise HilError(f"--duration must be > 0 s, got {cfg.duration!r}")
        self.key = self.profile.key()
        scenario = load_scenario(cfg.scenario)
        contract = load_contract()
        self.contract = contract
        run = pick_run(scenario, cfg.run)
        check_run_fits_wire(scenario, run, contract)
        self.built: BuiltRun = build_run(scenario, run, ts=contract.valve.cycle_time,
                                         over_can=True)
        self.stop_event = threading.Event()
        self.reason = "duration reached"
        #: the signal's name when a signal ended the session (the command exits 130)
        self.signalled: str | None = None
        self.rec: Recorder | None = None
        self.vrig: VirtualRig | None = None
        self._last: tuple[int, tuple[str, ...]] | None = None
        self._last_dist: tuple[float, float] | None = None

    def session_time(self, t: float) -> float:
        """The session time (s) of rig time ``t``: since the first valid command (the
        controller's time 0; lock-step: rig time itself), 0 before it."""
        t0 = self.vrig.t_first_cmd if self.vrig is not None else None
        return 0.0 if t0 is None else max(0.0, t - t0)

    def request_stop(self, why: str = "stopped", signalled: bool = False) -> None:
        """End the session at the next chance (signal handlers call this, ``signalled``)."""
        self.reason = why
        if signalled:
            self.signalled = why
        self.stop_event.set()

    # ---- the session -------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Open the bus, run until the duration or :meth:`request_stop`, end cleanly
        (valve neutral, final RigStatus); returns the rig's summary (with the session's
        path as ``log``)."""
        cfg, built = self.cfg, self.built
        run = built.run
        bus = self.profile.open()
        plant = None
        try:
            plant = FmuPlant(run.plant, cfg.fmu, dict(zip(STATES, run.x0, strict=True)))
            sched = built.schedule.at if built.schedule else None
            vrig = self.vrig = VirtualRig(
                bus, plant, contract=self.contract, params=run.plant,
                cmd_timeout=cfg.cmd_timeout, strict_init=cfg.strict_init, key=self.key,
                disturbance=None if sched is None else lambda t: sched(self.session_time(t)))
            vrig.hold_until_command = True
            if cfg.record:
                self.rec = self._recorder()
                vrig.frame_log = []
            vrig.on_cycle = self._observe
            try:
                self._run_node(vrig)
            except BaseException as exc:
                if self.rec is not None:
                    self.rec.abort(exc)
                    self.rec = None
                raise
            return self._finish(vrig)
        finally:
            if plant is not None:
                plant.close()
            bus.shutdown()

    def _run_node(self, vrig: VirtualRig) -> None:
        cfg = self.cfg
        vrig.begin()
        self._observe()
        mode = "lock-step" if cfg.lockstep else "real time"
        self.say(f"rig: ready on {self.profile.name} ({self.profile.interface}:"
                 f"{self.profile.channel}), {mode}, scenario {self.built.scenario.name!r} "
                 f"run {self.built.run.label!r}")
        if cfg.lockstep:
            self._lockstep(vrig)
        else:
            self._realtime(vrig)

    def _done(self, vrig: VirtualRig) -> bool:
        d = self.cfg.duration
        return self.stop_event.is_set() or (d is not None and vrig.time >= d - 1e-9)

    def _lockstep(self, vrig: VirtualRig) -> None:
        got_first = silent = False
        announced = -1  # the freshness sync count (controller session) last announced
        while not self._done(vrig):
            wait = (RESEND_INIT if not got_first else vrig.dt if silent
                    else self.cfg.lockstep_wait)
            got = await_command(vrig, wait)
            if not got_first:
                if not got:
                    vrig.begin()  # the power-up sample again, for a controller not yet up
                    self._drain()
                    continue
                got_first = True
            syncs = vrig.gate.verifier.syncs
            if not got and not silent and announced != syncs:
                # once per controller session (a stray frame after it went silent does
                # not announce it again), with the rig time of its last command
                announced = syncs
                last = vrig.t_last_cmd if vrig.t_last_cmd is not None else vrig.time
                self._note("warning", f"no command since rig t = {last:.3f} s (waited "
                           f"{wait:g} s): the controller is silent; the node counts its "
                           "own 1 ms cycles")
            silent = not got
            vrig.step(0.0)

    def _realtime(self, vrig: VirtualRig) -> None:
        # the node's thread as the in-process rig's: SCHED_FIFO one below the loop's
        # default (when permitted), short timer slack and scheduler slice
        rt = realtime_setup(RT_PRIORITY, slice_ns=SLICE_NS)
        vrig.realtime.start(time.perf_counter() + 0.002, lead=0.0,
                            rt_priority=RT_PRIORITY if rt.fifo else 0,
                            thread_init=lambda: thread_setup(slice_ns=SLICE_NS))
        try:
            while not self._done(vrig):
                self.stop_event.wait(0.05)
                if vrig.realtime.failure is not None:
                    self.reason = f"rig failure: {vrig.realtime.failure.message}"
                    break
        finally:
            vrig.realtime.stop()
            realtime_restore()

    def _finish(self, vrig: VirtualRig) -> dict[str, Any]:
        vrig.shut_down()
        state = self._state_name(vrig.state)
        self._note("info", f"ended ({self.reason}): {state}, valve neutral "
                   f"{VALVE_NEUTRAL:.3f} V, final RigStatus sent")
        self._drain()
        summary = vrig.summary()
        summary["ended"] = self.reason
        summary["t_first_command_s"] = vrig.t_first_cmd
        # real time: how late the node's cycles woke (s → µs), from the first command on
        summary["lateness_us"] = vrig.realtime.lateness.percentiles_us(("p50", "p99", "max"))
        if vrig.realtime.failure is not None and self.rec is not None:
            self.rec.event(**vrig.realtime.failure.event())
        if self.rec is not None:
            path = self.rec.close(status="ok" if vrig.realtime.failure is None else "error",
                                  counts={"cycles": vrig.cycles, "sent": vrig.sent,
                                          "cmd_frames": summary["cmd_frames"]})
            summary["log"] = str(path)
            self.rec = None
        return summary

    # ---- what the node reports -----------------------------------------------------------
    def _state_name(self, state: int) -> str:
        return self.contract.value_name("status", "State", state) or str(state)

    def _note(self, level: str, text: str) -> None:
        t = self.vrig.time if self.vrig is not None else 0.0
        self.say(f"rig t = {t:.3f} s: {text}")
        if self.rec is not None:
            self.rec.event(self.session_time(t), level, "rig.node", text)

    def _observe(self) -> None:
        """After every node cycle: a state change in words, and the rig-side records."""
        vrig = self.vrig
        assert vrig is not None
        faults = tuple(sorted(vrig.latched))
        key = (vrig.state, faults)
        if key != self._last:
            self._last = key
            valve = ("valve neutral" if vrig.state != STATE_ACTIVE
                     else f"valve {vrig.valve:.3f} V")
            why = ""
            if vrig.evidence and ({"CmdAuthError", "SecondSender"} & set(faults)):
                t_e, i_e, d_e, w_e = vrig.evidence[-1]
                why = (f"; evidence: {w_e} — ID 0x{i_e:03X} data {d_e.hex()} at rig t = "
                       f"{t_e:.3f} s")
            self._note("warning" if faults else "info",
                       f"{self._state_name(vrig.state)}"
                       f"{' (' + ', '.join(faults) + ')' if faults else ''}, {valve}{why}")
        rec = self.rec
        if rec is None:
            return
        if vrig.t_first_cmd is None and vrig.cycles > 0:  # held, waiting for a controller
            if vrig.frame_log:
                vrig.frame_log.clear()
            return
        t = self.session_time(vrig.time)
        rec.plant(t, *vrig.outputs)
        rec.controller(max(0.0, t - vrig.dt), vrig.cmd_voltage - VALVE_NEUTRAL,
                       vrig.valve - VALVE_NEUTRAL, 0.0,
                       0 if vrig.state == STATE_ACTIVE else FLAG_SAFE)
        if vrig.disturbance is not None:
            dist = vrig.disturbance(t)
            if dist != self._last_dist:
                self._last_dist = dist
                rec.disturbance(t, *dist)
        self._drain()

    def _drain(self) -> None:
        vrig, rec = self.vrig, self.rec
        if vrig is None or rec is None or not vrig.frame_log:
            return
        log, vrig.frame_log = vrig.frame_log, []
        for t, i, d, rx, cls in log:
            rec.can(self.session_time(t), i, d, rx, cls)

    def _recorder(self) -> Recorder:
        cfg, built = self.cfg, self.built
        meta = hil_metadata(built, profile=self.profile, lockstep=cfg.lockstep,
                            duration=cfg.duration if cfg.duration is not None else math.inf,
                            cmd_timeout=cfg.cmd_timeout)
        meta["rig_node"] = {"side": "rig", "lockstep_wait": cfg.lockstep_wait,
                            "strict_init": cfg.strict_init,
                            "profile": self.profile.name}
        attachments: dict[str, bytes | str] = {
            "scenario.toml": built.scenario.source or "",
            "pendulum.dbc": self.contract.path.read_bytes()}
        if self.profile.path is not None:
            attachments["profile.toml"] = self.profile.path.read_bytes()
        return Recorder.create(cfg.out, scenario=f"rig-{built.scenario.session_name(built.run)}",
                               metadata=meta, attachments=attachments,
                               clock="virtual" if cfg.lockstep else "wall",
                               can_log=cfg.can_log)
