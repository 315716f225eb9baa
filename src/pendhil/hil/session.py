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
import sys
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
    if len(scenario.runs) > 1:
        print(f"pendhil hil: scenario {scenario.name!r} has {len(scenario.runs)} runs; "
              f"running the first ({scenario.runs[0].label!r})", file=sys.stderr)
    run = scenario.runs[0]
    duration = scenario.duration if cfg.duration is None else float(cfg.duration)
    if not duration > 0 or not math.isfinite(duration):
        raise HilError(f"--duration must be > 0 s, got {cfg.duration!r}")
    block, gains = build_controller(run, ts)
    est_info = run.estimator.type
    if run.estimator.type == "luenberger" or (run.estimator.type == "kalman"
                                              and any(run.sensors.resolution)):
        estimator = build_estimator(run, ts)
    else:
        # the Kalman filter for the sensors on the wire (the scenario's 'none' assumes the
        # full state, which CAN does not carry; a Kalman without a sensor model would
        # assume perfect sensors)
        from ..control import Estimator

        e = run.estimator
        estimator = Estimator.kalman(run.plant, ts, force_noise=e.force_noise,
                                     torque_noise=e.torque_noise,
                                     actuator_noise=e.actuator_noise,
                                     resolution=wire_resolution(run.plant),
                                     noise=run.sensors.noise)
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
            rec = Recorder.create(
                cfg.out, scenario=f"hil-{scenario.name}",
                metadata={"hil": {"profile": profile.name, "interface": profile.interface,
                                  "channel": profile.channel, "bitrate": profile.bitrate,
                                  "mode": "lockstep" if cfg.lockstep else "realtime",
                                  "duration": duration,
                                  "faults": [f.describe() for f in cfg.faults]},
                          "scenario": {"name": scenario.name, "run": run.label,
                                       "x0": list(run.x0)},
                          "controller": gains, "estimator": {"type": est_info}},
                attachments=attachments, clock="virtual" if cfg.lockstep else "wall")
            runner.recorder = rec
            runner.loop.recorder = rec
            rec.event(0.0, "info", "hil.start",
                      f"{'lock-step' if cfg.lockstep else 'real time'} on {profile.name} "
                      f"({profile.interface}:{profile.channel}), {duration:g} s, faults: "
                      f"{', '.join(f.describe() for f in cfg.faults) or 'none'}")
        result = runner.run(duration, kill_controller_at=cfg.kill_controller_at)
        result.extra.update(scenario=scenario.name, run=run.label, duration=duration,
                            estimator=est_info, controller=gains.get("type"))
    except BaseException:
        if rec is not None:  # keep what was recorded
            rec.close(status="error")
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
