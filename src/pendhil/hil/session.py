"""One HIL session from a scenario and a bus profile (``pendhil hil``, benchmarks, tests).

The scenario (``pendhil.cosim.scenarios``) gives the plant parameters and initial state
of the virtual rig, the controller (designed exactly as ``pendhil sim`` does:
``cosim.master.build_controller``) and the estimator. Over CAN only y = [x, θ, F] is
measured, so a scenario whose estimator is ``none`` (the co-simulation's full-state
assumption) runs here with the steady-state Kalman filter for the wire's resolutions
(:func:`wire_resolution`). The scenario's own sensor model is not used: the rig's
sensors are the ones on the wire (:class:`pendhil.can.virtual_rig.SensorModel`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..can.contract import load_contract
from ..can.faults import Fault
from ..can.profiles import BusProfile, load_profile
from ..can.virtual_rig import CMD_TIMEOUT
from ..errors import PendhilError
from ..loop import ControlLoop
from .runner import GuardedRig, HilResult, HilRunner
from .watchdog import WatchdogConfig


class HilError(PendhilError):
    """A HIL session cannot start (bad scenario for HIL, bus, FMU …)."""


def wire_resolution(params: Any = None) -> tuple[float, float, float]:
    """Quantisation steps of y = [x, θ, F] as the controller receives them over CAN: the
    encoder resolutions of the DBC and A_p · 20 Pa · √2 for the force from two pressures."""
    from ..plant import PendulumParams

    c = load_contract()
    p = params or PendulumParams()
    e, pr = c.encoder, c.pressure
    q_p = pr.signals[pr.index["PressureA"]].scale
    return (e.signals[e.index["Position"]].scale, e.signals[e.index["Angle"]].scale,
            p.A_p * q_p * math.sqrt(2.0))


def pick_run(scenario: Any, label: str | None) -> Any:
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


def check_run_fits_wire(scenario: Any, run: Any, contract: Any = None) -> None:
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


def session_metadata(scenario: Any, run: Any, gains: dict[str, Any], *, profile: BusProfile,
                     lockstep: bool, duration: float, faults: Sequence[Fault] = (),
                     estimator: Any = None, estimator_note: str = "",
                     estimator_resolution: Sequence[float] = (),
                     cmd_timeout: float = CMD_TIMEOUT) -> dict[str, Any]:
    """The metadata of a HIL session: the co-simulation's records
    (:func:`pendhil.cosim.master.session_metadata`: scenario with Ts, plant parameters,
    gains at full precision with the requested poles) — with the ``estimator`` and
    ``sensors`` records replaced by what runs over CAN (the estimator actually used, with
    its gain and noise model; the sensors on the wire with the DBC's resolutions) — plus
    the ``hil`` record (bus profile, mode, duration, faults, rig-side timeout)."""
    from ..cosim.master import session_metadata as cosim_metadata

    meta = cosim_metadata(scenario, run, gains)
    c = load_contract()
    e, p = c.encoder, c.pressure
    meta["sensors"] = {
        "model": "wire", "source": c.path.name,
        "resolution": list(wire_resolution(run.plant)),  # y = [x (m), θ (rad), F (N)]
        "position_m_per_count": e.signals[e.index["Position"]].scale,
        "angle_rad_per_count": e.signals[e.index["Angle"]].scale,
        "pressure_pa_per_count": p.signals[p.index["PressureA"]].scale,
        "supply_pa_per_count": p.signals[p.index["Supply"]].scale,
        "valve_v_per_count": c.valve.signals[c.valve.index["Voltage"]].scale,
        "noise": [0.0, 0.0, 0.0]}
    est: dict[str, Any] = {"type": run.estimator.type if estimator is None else
                           ("luenberger" if run.estimator.type == "luenberger" else "kalman"),
                           "scenario_type": run.estimator.type}
    if estimator_note:
        est["note"] = estimator_note
    if estimator is not None:
        spec = run.estimator
        if est["type"] == "kalman":
            est.update(force_noise=spec.force_noise, torque_noise=spec.torque_noise,
                       actuator_noise=spec.actuator_noise,
                       resolution=[float(v) for v in estimator_resolution],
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
                   "faults": [f.describe() for f in faults]}
    return meta


def disturbance_function(run: Any) -> Callable[[float], tuple[float, float]] | None:
    """(F_dist, tau_dist) at rig time t from the run's rectangular pulses (None: none)."""
    pulses = tuple(run.disturbances)
    if not pulses:
        return None

    def at(t: float) -> tuple[float, float]:
        F = tau = 0.0
        for d in pulses:
            if d.t <= t + 1e-12 < d.t + d.duration:
                if d.kind == "force":
                    F += d.amplitude
                else:
                    tau += d.amplitude
        return F, tau
    return at


@dataclass
class SessionConfig:
    """Everything ``pendhil hil`` takes."""

    profile: str | Path = "virtual"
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
    rt_priority: int = 50  # SCHED_FIFO priority asked for in real time (0: do not ask)
    #: timing knobs of :class:`HilRunner` (``margin``, ``spin``, ``slice_ns``,
    #: ``record_every``, ``rig_lead``): the benchmark's experiments; defaults otherwise
    timing: dict[str, Any] = field(default_factory=dict)


def run_session(cfg: SessionConfig) -> tuple[HilResult, Path | None]:
    """Run one session; returns the result and the MCAP path (None without recording).

    Raises :class:`HilError` / ``ScenarioError`` / ``ProfileError`` / ``FmuError`` before
    the first cycle; once running, faults end in the safe state, never in an exception
    that loses the log (the session is closed with status "error" then)."""
    from ..cosim.master import build_controller, build_estimator
    from ..cosim.plant import STATES, FmuPlant
    from ..cosim.scenarios import load_scenario

    profile: BusProfile = load_profile(cfg.profile)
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
    block, gains = build_controller(run, ts)
    est_info = run.estimator.type
    wire = wire_resolution(run.plant)
    if run.estimator.type == "luenberger" or (run.estimator.type == "kalman"
                                              and any(run.sensors.resolution)):
        estimator = build_estimator(run, ts)
        est_resolution = tuple(run.sensors.resolution)
    else:
        # the Kalman filter for the sensors on the wire (the scenario's 'none' assumes the
        # full state, which CAN does not carry; a Kalman without a sensor model would
        # assume perfect sensors)
        from ..control import Estimator

        e = run.estimator
        estimator = Estimator.kalman(run.plant, ts, force_noise=e.force_noise,
                                     torque_noise=e.torque_noise,
                                     actuator_noise=e.actuator_noise,
                                     resolution=wire, noise=run.sensors.noise)
        est_resolution = wire
        if run.estimator.type == "none":
            est_info = "kalman (the scenario's 'none' needs the full state; CAN carries y)"
        else:
            est_info = "kalman (sensor resolution of the wire)"
    def make_loop(rig: GuardedRig) -> ControlLoop:
        return ControlLoop(rig, block, estimator, None)  # the recorder is attached below

    def make_plant() -> Any:
        return FmuPlant(run.plant, cfg.fmu, dict(zip(STATES, run.x0, strict=True)))

    # buses, rig node and plant first: a bus that cannot be opened leaves no empty session
    runner = HilRunner(profile, make_loop, make_plant=make_plant, lockstep=cfg.lockstep,
                       faults=cfg.faults, seed=cfg.seed, recorder=None,
                       watchdog=cfg.watchdog, max_age=cfg.max_age,
                       cmd_timeout=cfg.cmd_timeout,
                       disturbance=disturbance_function(run), params=run.plant,
                       rig_options=cfg.rig_options, rt_priority=cfg.rt_priority,
                       metrics_options={"u_limit": run.u_limit(),
                                        "disturbance_times": [d.t for d in run.disturbances],
                                        "x_stroke": run.plant.stroke},
                       **cfg.timing)
    rec = None
    try:
        if cfg.record:
            from ..log import Recorder

            attachments: dict[str, bytes | str] = {
                "scenario.toml": scenario.source or "",
                "pendulum.dbc": contract.path.read_bytes()}
            if profile.path is not None:
                attachments["profile.toml"] = profile.path.read_bytes()
            meta = session_metadata(
                scenario, run, gains, profile=profile, lockstep=cfg.lockstep,
                duration=duration, faults=cfg.faults, estimator=estimator,
                estimator_note=est_info, estimator_resolution=est_resolution,
                cmd_timeout=cfg.cmd_timeout)
            # named as pendhil sim names its sessions, with "hil-" in front
            rec = Recorder.create(
                cfg.out, scenario=f"hil-{scenario.session_name(run)}", metadata=meta,
                attachments=attachments, clock="virtual" if cfg.lockstep else "wall")
            runner.recorder = rec
            runner.loop.recorder = rec
            rec.event(0.0, "info", "hil.start",
                      f"{'lock-step' if cfg.lockstep else 'real time'} on {profile.name} "
                      f"({profile.interface}:{profile.channel}), {duration:g} s, faults: "
                      f"{', '.join(f.describe() for f in cfg.faults) or 'none'}")
        result = runner.run(duration, kill_controller_at=cfg.kill_controller_at)
        result.extra.update(scenario=scenario.name, run=run.label,
                            runs=[r.label for r in scenario.runs], duration=duration,
                            estimator=est_info, controller=gains.get("type"))
    except BaseException as exc:
        if rec is not None:  # keep what was recorded; Ctrl-C → "interrupted", file named
            rec.abort(exc)
        raise
    finally:
        runner.close()
        if runner.vrig is not None:
            close = getattr(runner.vrig.plant, "close", None)
            if callable(close):
                close()
    path = None
    if rec is not None:
        if result.safety_events:
            ev = result.safety_events[0]
            rec.event(float(ev["t"]), "warning", "hil.safe",  # type: ignore[arg-type]
                      f"safe state since {result.safe_state_reached_s} s: {ev['reason']}")
        path = rec.close(status="ok", counts={
            "cycles": result.extra.get("cycles"), "frames": result.frames,
            "safety_events": len(result.safety_events), "balanced": result.balanced})
        result.extra["log"] = str(path)
    return result, path
