"""One HIL session from a scenario and a bus profile (``pendhil hil``, benchmarks, tests).

The scenario (``pendhil.scenario``) gives the plant parameters and initial state of the
virtual rig; the run is built exactly as ``pendhil sim`` builds it
(``pendhil.scenario.build_run``): controller, disturbance schedule, metrics options,
metadata. Over CAN only y = [x, θ, F] is measured, so a scenario whose estimator is
``none`` (the co-simulation's full-state assumption) runs here with the steady-state
Kalman filter for the wire's resolutions (``build_run(..., over_can=True)``). The
scenario's own sensor model is not used: the rig's sensors are the ones on the wire
(:class:`pendhil.can.virtual_rig.SensorModel`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..can.contract import WireContract, load_contract, signal_scale, wire_resolution
from ..can.faults import Fault
from ..can.profiles import BusProfile, load_profile
from ..can.virtual_rig import CMD_TIMEOUT
from ..cosim.plant import STATES, FmuPlant
from ..errors import PendhilError
from ..log import Recorder
from ..loop import ControlLoop
from ..scenario import BuiltRun, RunSpec, Scenario, build_run, load_scenario
from .config import LinkConfig, RunnerTiming
from .guard import GuardedRig
from .result import HilResult
from .runner import HilRunner
from .watchdog import WatchdogConfig


class HilError(PendhilError):
    """A HIL session cannot start (bad scenario for HIL, bus, FMU …)."""


def pick_run(scenario: Scenario, label: str | None) -> RunSpec:
    """The run of ``scenario`` labelled ``label`` (None: the first). Raises
    :class:`HilError` naming the labels there are."""
    runs = scenario.runs
    if label is None:
        return runs[0]
    for r in runs:
        if r.label == label:
            return r
    raise HilError(f"scenario {scenario.name!r} has no run {label!r}; its runs: "
                   f"{', '.join(repr(r.label) for r in runs)}")


def check_run_fits_wire(scenario: Scenario, run: RunSpec,
                        contract: WireContract | None = None) -> None:
    """Raise :class:`HilError` when the run's plant stroke (end stops at ±stroke) is
    beyond what the wire's encoder position can carry (the DBC's ``Encoder.Position``
    range): beyond it the measured x saturates — the slider could run into a far end stop
    while the controller sees the range limit, and the stroke watchdog (5 mm inside the
    end stops) could never trip."""
    c = contract or load_contract()
    lo, hi = c.signal_range("encoder", "Position")
    reach = min(-lo, hi)
    stroke = float(run.plant.stroke)
    if stroke <= reach:
        return
    fits = [r.label for r in scenario.runs if float(r.plant.stroke) <= reach]
    which = (f"this scenario's {', '.join(repr(label) for label in fits)}" if fits else
             "none of this scenario's runs has one; the default, friction and "
             "measured-output scenarios and the short-rail runs of paper-fig6/7/8 do")
    raise HilError(
        f"run {run.label!r} of scenario {scenario.name!r} has a ±{stroke:g} m stroke, but "
        f"the wire's Encoder.Position ({c.path.name}) covers only {lo:g} … {hi:g} m: "
        "beyond that the measured x saturates and the stroke watchdog (5 mm inside the end "
        f"stops) could never trip. Pick a run with stroke ≤ {reach:g} m ({which}), or use "
        "`pendhil sim` for long-rail studies")


def check_faults_in_run(faults: Sequence[Fault], duration: float) -> None:
    """Raise :class:`HilError` for a fault that starts at or after the end of the run
    (it would act on no frame), as scenario disturbances outside the run are refused."""
    for f in faults:
        if f.start >= duration:
            raise HilError(f"fault {f.describe()!r} starts at {f.start:g} s, at or after the "
                           f"end of the {duration:g} s run: it would act on no frame; give "
                           f"a START before {duration:g} s or a longer --duration")


def hil_metadata(built: BuiltRun, *, profile: BusProfile, lockstep: bool, duration: float,
                 faults: Sequence[Fault] = (), cmd_timeout: float = CMD_TIMEOUT
                 ) -> dict[str, Any]:
    """The metadata of a HIL session: the run's records (:meth:`BuiltRun.metadata`:
    scenario with Ts, plant parameters, gains at full precision with the requested poles)
    — with the ``estimator`` and ``sensors`` records replaced by what runs over CAN (the
    estimator actually used, with its gain and noise model; the sensors on the wire with
    the DBC's resolutions) — plus the ``hil`` record (bus profile, mode, duration, faults,
    rig-side timeout)."""
    run, choice = built.run, built.estimation
    meta = built.metadata()
    c = load_contract()
    meta["sensors"] = {
        "model": "wire", "source": c.path.name,
        "resolution": list(wire_resolution(run.plant.A_p)),  # y = [x (m), θ (rad), F (N)]
        "position_m_per_count": signal_scale("encoder", "Position", c),
        "angle_rad_per_count": signal_scale("encoder", "Angle", c),
        "pressure_pa_per_count": signal_scale("pressure", "PressureA", c),
        "supply_pa_per_count": signal_scale("pressure", "Supply", c),
        "valve_v_per_count": signal_scale("valve", "Voltage", c),
        "noise": [0.0, 0.0, 0.0]}
    estimator = choice.estimator
    est: dict[str, Any] = {"type": run.estimator.type if estimator is None else
                           ("luenberger" if run.estimator.type == "luenberger" else "kalman"),
                           "scenario_type": run.estimator.type}
    if choice.note:
        est["note"] = choice.note
    if estimator is not None:
        spec = run.estimator
        if est["type"] == "kalman":
            est.update(force_noise=spec.force_noise, torque_noise=spec.torque_noise,
                       actuator_noise=spec.actuator_noise,
                       resolution=[float(v) for v in choice.resolution],
                       noise=list(run.sensors.noise))
        else:
            est["poles"] = list(spec.poles)
        est["M"] = [[float(v) for v in row] for row in estimator.M]
        est["error_poles_z"] = [complex(v) for v in estimator.error_poles]
    meta["estimator"] = est
    meta["hil"] = {"profile": profile.name, "interface": profile.interface,
                   "channel": profile.channel, "bitrate": profile.bitrate,
                   "mode": "lockstep" if lockstep else "realtime", "duration": duration,
                   "ts": c.valve.cycle_time, "cmd_timeout": cmd_timeout,
                   "rig": "internal" if profile.rig == "virtual" else "external",
                   "faults": [f.describe() for f in faults]}
    return meta


@dataclass
class SessionConfig:
    """Everything ``pendhil hil`` takes."""

    #: a shipped profile's name, a .toml file, or a resolved :class:`BusProfile` (what
    #: ``--profile`` with ``--interface/--channel/--bitrate`` selects)
    profile: str | Path | BusProfile = "virtual"
    scenario: str | Path | None = None
    run: str | None = None  # the label of the scenario's run (None: the first)
    lockstep: bool = False
    duration: float | None = None  # None: the scenario's
    faults: Sequence[Fault] = ()
    out: str | Path | None = None
    record: bool = True
    seed: int = 0
    fmu: str | Path | None = None
    kill_controller_at: float | None = None
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    max_age: float | None = None
    cmd_timeout: float = CMD_TIMEOUT  # the rig's own command timeout, s
    rig_options: dict[str, Any] = field(default_factory=dict)
    #: how the real-time loop keeps its deadlines (SCHED_FIFO priority, slice, margins):
    #: the benchmark's experiments; the defaults otherwise
    timing: RunnerTiming = field(default_factory=RunnerTiming)
    #: "internal" (the VirtualRig in this process), "external" (a rig this session did
    #: not start: ``pendhil rig`` or a real node) or None (the profile's ``rig``)
    rig: str | None = None
    #: a CAN log of every frame beside the session, in the format its suffix names
    #: (python-can's writers: .log candump, .asc, .blf, .csv), written by the session's
    #: writer off the control loop; needs ``record``
    can_log: str | Path | None = None
    #: an external rig found in FAULT gets the reset handshake whatever it latched
    #: (:mod:`pendhil.hil.lifecycle`; else only a lone CmdTimeout)
    reset_rig: bool = False

    def link(self) -> LinkConfig:
        """The runner's link configuration from these options."""
        return LinkConfig(lockstep=self.lockstep, faults=tuple(self.faults), seed=self.seed,
                          max_age=self.max_age, cmd_timeout=self.cmd_timeout,
                          rig_options=dict(self.rig_options))


def with_rig(profile: BusProfile, rig: str | None) -> BusProfile:
    """``profile`` with the rig ``"internal"`` (the VirtualRig thread of this process) or
    ``"external"`` (a rig on the bus this session did not start); None keeps the
    profile's. Raises :class:`HilError` for another value, and for an external rig on
    python-can's in-process ``virtual`` bus, which no other process can reach."""
    if rig is None:
        return profile
    if rig not in ("internal", "external"):
        raise HilError(f"--rig must be internal or external, got {rig!r}")
    if rig == "external" and profile.interface == "virtual":
        raise HilError(f"profile {profile.name!r} is python-can's in-process virtual bus: "
                       "no rig outside this process can reach it; --rig external needs a "
                       "bus between processes (vcan0, remote, an adapter)")
    return dataclasses.replace(profile, rig="virtual" if rig == "internal" else "external")


def _prepare(cfg: SessionConfig) -> tuple[BusProfile, WireContract, BuiltRun, float]:
    """Profile, contract, the built run and the duration (s), every check done."""
    base = cfg.profile if isinstance(cfg.profile, BusProfile) else load_profile(cfg.profile)
    profile: BusProfile = with_rig(base, cfg.rig)
    scenario = load_scenario(cfg.scenario)
    contract = load_contract()
    ts = contract.valve.cycle_time
    if abs(scenario.ts - ts) > 1e-12:
        raise HilError(f"scenario {scenario.name!r} has ts = {scenario.ts:g} s but the bus "
                       f"runs at the DBC's cycle time {ts:g} s")
    run = pick_run(scenario, cfg.run)
    check_run_fits_wire(scenario, run, contract)
    duration = scenario.duration if cfg.duration is None else float(cfg.duration)
    if not duration > 0 or not math.isfinite(duration):
        raise HilError(f"--duration must be > 0 s, got {cfg.duration!r}")
    check_faults_in_run(cfg.faults, duration)
    for name, v in (("--status-timeout", cfg.timing.status_timeout),
                    ("--lockstep-wait", cfg.timing.lockstep_wait)):
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise HilError(f"{name} must be > 0 s, got {v!r}")
    return profile, contract, build_run(scenario, run, ts=ts, over_can=True), duration


def _recorder(cfg: SessionConfig, profile: BusProfile, contract: WireContract,
              built: BuiltRun, duration: float) -> Recorder:
    """The session's recorder, named as ``pendhil sim`` names its sessions with "hil-"
    in front, with the scenario, DBC and profile attached."""
    scenario = built.scenario
    attachments: dict[str, bytes | str] = {
        "scenario.toml": scenario.source or "",
        "pendulum.dbc": contract.path.read_bytes()}
    if profile.path is not None:
        attachments["profile.toml"] = profile.path.read_bytes()
    meta = hil_metadata(built, profile=profile, lockstep=cfg.lockstep, duration=duration,
                        faults=cfg.faults, cmd_timeout=cfg.cmd_timeout)
    rec = Recorder.create(
        cfg.out, scenario=f"hil-{scenario.session_name(built.run)}", metadata=meta,
        attachments=attachments, clock="virtual" if cfg.lockstep else "wall",
        can_log=cfg.can_log)
    rec.event(0.0, "info", "hil.start",
              f"{'lock-step' if cfg.lockstep else 'real time'} on {profile.name} "
              f"({profile.interface}:{profile.channel}), {duration:g} s, faults: "
              f"{', '.join(f.describe() for f in cfg.faults) or 'none'}")
    return rec


def run_session(cfg: SessionConfig) -> tuple[HilResult, Path | None]:
    """Run one session; returns the result and the MCAP path (None without recording).

    Raises :class:`HilError` / ``ScenarioError`` / ``ProfileError`` / ``FmuError`` before
    the first cycle; once running, faults end in the safe state, never in an exception
    that loses the log (the session is closed with status "error" then)."""
    profile, contract, built, duration = _prepare(cfg)
    run = built.run

    def make_loop(rig: GuardedRig) -> ControlLoop:
        return ControlLoop(rig, built.block, built.estimator)

    def make_plant() -> FmuPlant:
        return FmuPlant(run.plant, cfg.fmu, dict(zip(STATES, run.x0, strict=True)))

    # buses, rig node and plant first: a bus that cannot be opened leaves no empty session
    with HilRunner(profile, make_loop, make_plant=make_plant, params=run.plant,
                   link=cfg.link(), timing=cfg.timing, watchdog=cfg.watchdog,
                   disturbance=built.schedule.at if built.schedule else None,
                   metrics_options=built.metrics) as runner:
        runner.reset_rig = cfg.reset_rig
        rec = None
        try:
            if cfg.record:
                rec = _recorder(cfg, profile, contract, built, duration)
                runner.attach(rec)
            result = runner.run(duration, kill_controller_at=cfg.kill_controller_at)
            result.extra.update(scenario=built.scenario.name, run=run.label,
                                runs=[r.label for r in built.scenario.runs],
                                duration=duration, estimator=built.estimation.note,
                                controller=built.gains.get("type"))
        except BaseException as exc:
            if rec is not None:  # keep what was recorded; Ctrl-C → "interrupted", file named
                rec.abort(exc)
            raise
    path = None
    if rec is not None:
        if runner.safety.events:
            ev = runner.safety.events[0]
            rec.event(ev.t, "warning", "hil.safe",
                      f"safe state since {result.safe_state_reached_s} s: {ev.reason}")
        path = rec.close(status="ok", counts={
            "cycles": result.extra.get("cycles"), "frames": result.frames,
            "safety_events": len(result.safety_events), "balanced": result.balanced})
        result.extra["log"] = str(path)
    return result, path
