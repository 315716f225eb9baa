"""Scenarios: what a co-simulation (or HIL) session runs, as TOML, validated before the run.

A scenario file (the shipped ones are in ``scenarios/*.toml`` next to this module)::

    name = "paper-fig6"            # optional, default: the file stem
    description = "…"
    duration = 12.0                # s
    ts = 0.001                     # s, the controller period (and FMU step)

    [plant]                        # PendulumParams overrides (SI), e.g. friction = "viscous"
    # set = "zagreb-fsb"           # start from a parameter set (pendhil.plant.sets)
    # actuator = "pneumatic"       # "paper" (eq. 22) | "pneumatic" (docs/pneumatic-model.md)
    [initial]
    x0 = [0, 0, 0.01, 0, 0, 0]     # eq. (22) order: x, ẋ, θ, θ̇, F, Ḟ
    [controller]
    type = "state-pi"              # "state-pi" (Theorem 1) | "state-p" (Ackermann)
    poles = ["-3+2j", "-3-2j", "-1+1.5j", "-1-1.5j", -5, -5, -20]  # n+1 (state-pi) or n
    member = "paper"               # "paper" | "integrate:N" | "min-norm"
    design = "discrete"            # "discrete" (ZOH at ts) | "continuous" (gains of the paper)
    model = "plant"                # design (and estimator) model: "plant" (the plant in use:
                                   # the pneumatic actuator's linearisation in the paper's
                                   # form) | "paper" (the paper's eq. 24 as given)
    at = 0.0                       # m: where model = "plant" linearises the pneumatic
                                   # actuator (inside the stroke; 0 = mid-stroke)
    Kp = [...]; KI = [...]; K = [...]   # explicit gains instead of a design (optional)
    u_limit = "force"              # "valve" (±u_max) | "force" (±u_force_limit) | a number (V)
    antiwindup = "clamping"        # none | clamping | back-calculation | tracking
    Kb = 100.0                     # 1/s
    rate_limit = 1000.0            # V/s (optional)
    on_fault = "hold"              # hold | safe
    [estimator]
    type = "none"                  # none (true FMU state) | kalman | luenberger
    poles = [...]                  # luenberger only (continuous, rad/s)
    force_noise = 20.0             # kalman: process noise on the slider, N
    [sensors]                      # the rig's measurement y = [x, θ, F]
    resolution = "wire"            # what the controller decodes from CAN (the DBC's scales,
                                   # F from two quantised pressures), the same as `pendhil hil`
    # resolution = [1e-5, 3.835e-4, 0.0622]  # or generic quantisation steps (m, rad, N);
    noise = [0, 0, 0.3]            # 0 = none; standard deviations (not with "wire")
    seed = 1
    [[disturbances]]
    kind = "torque"                # "torque" (tau_dist, N·m) | "force" (F_dist, N)
    t = 8.0                        # s, start of the pulse
    duration = 0.05                # s
    amplitude = 0.01               # N·m or N
    [[runs]]                       # optional variants; each overrides the tables above
    label = "no anti-windup"
    controller = { antiwindup = "none" }

Every key is checked: an unknown key, a wrong type or a value out of range raises
:class:`ScenarioError` naming the key (``controller.antiwindup`` …) before anything runs.
Ranges: ``initial.x0`` within the stroke (|x| ≤ ``plant.stroke``), |θ| ≤ π, |F| ≤ the
force limit A_p (p_s − p_0); each ``sensors.resolution`` / ``sensors.noise`` channel at
most the channel's span (2·stroke m, 2π rad, 2·force limit N); the initial rates, the
estimator's process noises and disturbance amplitudes at most ``SANITY_BOUND`` (1e6 SI).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

from ..control import ANTIWINDUP_MODES, FAULT_OUTPUTS
from ..plant import PARAMETER_SETS, TEXT_PARAMETERS, ParameterError, PendulumParams
from .checks import (
    check_keys,
    choice,
    fail,
    number,
    numbers,
    poles,
    table,
)
from .runspec import (
    CONTROLLER_TYPES,
    DESIGN_MODELS,
    DESIGNS,
    DISTURBANCE_KINDS,
    ESTIMATOR_TYPES,
    ControllerSpec,
    Disturbance,
    DisturbanceKind,
    EstimatorSpec,
    RunSpec,
    Scenario,
    SensorSpec,
)
from .wire import wire_resolution

#: the validated scenario's types live in :mod:`.runspec`; importable from here as well
__all__ = ["ControllerSpec", "Disturbance", "EstimatorSpec", "RunSpec", "Scenario",
           "SensorSpec", "parse_scenario"]

_CONTROLLER_KEYS = tuple(f.name for f in dataclasses.fields(ControllerSpec))
_ESTIMATOR_KEYS = tuple(f.name for f in dataclasses.fields(EstimatorSpec))
_SENSOR_KEYS = tuple(f.name for f in dataclasses.fields(SensorSpec) if f.name != "wire")
_PLANT_KEYS = ("set", *(f.name for f in dataclasses.fields(PendulumParams)))
_TOP_KEYS = ("name", "description", "duration", "ts", "plant", "initial", "controller",
             "estimator", "sensors", "disturbances", "runs")
_RUN_KEYS = ("label", "plant", "initial", "controller", "estimator", "sensors",
             "disturbances")


def _controller(where: str, t: Mapping[str, Any], plant: PendulumParams) -> ControllerSpec:
    p = "controller."
    check_keys(where, p, t, _CONTROLLER_KEYS)
    kw: dict[str, Any] = {}
    if "type" in t:
        kw["type"] = choice(where, p + "type", t["type"], CONTROLLER_TYPES)
    if "poles" in t:
        kw["poles"] = poles(where, p + "poles", t["poles"])
    if "member" in t:
        m = t["member"]
        if not isinstance(m, str) or not (m in ("paper", "min-norm")
                                          or (m.startswith("integrate:")
                                              and m[10:].isdigit())):
            raise fail(where, p + "member",
                        f"must be 'paper', 'min-norm' or 'integrate:N', got {m!r}")
        kw["member"] = m
    if "design" in t:
        kw["design"] = choice(where, p + "design", t["design"], DESIGNS)
    if "model" in t:
        kw["model"] = choice(where, p + "model", t["model"], DESIGN_MODELS)
    if "at" in t:
        kw["at"] = number(where, p + "at", t["at"])
    for g in ("Kp", "KI", "K"):
        if g in t:
            kw[g] = numbers(where, p + g, t[g], 6)
    if "u_limit" in t:
        v = t["u_limit"]
        kw["u_limit"] = (v if isinstance(v, str) and v in ("valve", "force")
                         else number(where, p + "u_limit", v, positive=True)
                         if not isinstance(v, str) else None)
        if kw["u_limit"] is None:
            raise fail(where, p + "u_limit",
                        f"must be 'valve', 'force' or a number of volts, got {v!r}")
    if "antiwindup" in t:
        kw["antiwindup"] = choice(where, p + "antiwindup", t["antiwindup"], ANTIWINDUP_MODES)
    if "Kb" in t:
        kw["Kb"] = number(where, p + "Kb", t["Kb"], positive=True)
    if "rate_limit" in t:
        kw["rate_limit"] = number(where, p + "rate_limit", t["rate_limit"], positive=True)
    if "on_fault" in t:
        kw["on_fault"] = choice(where, p + "on_fault", t["on_fault"], FAULT_OUTPUTS)
    spec = ControllerSpec(**kw)
    if spec.at != 0.0 and (plant.actuator != "pneumatic" or spec.model != "plant"):
        raise fail(where, p + "at", "an operating point is for designing from the pneumatic "
                   "plant (plant.actuator = 'pneumatic', controller.model = 'plant'): the "
                   "paper's model is linear")
    if abs(spec.at) >= plant.stroke:
        raise fail(where, p + "at", f"the operating point {spec.at!r} m must lie inside the "
                   f"stroke, |at| < plant.stroke = {plant.stroke!r} m")
    if ("Kp" in kw) != ("KI" in kw):
        raise fail(where, p + ("KI" if "Kp" in kw else "Kp"),
                    "explicit state-PI gains need both Kp and KI")
    if spec.type == "state-p" and ("Kp" in kw or "KI" in kw):
        raise fail(where, p + "Kp", "a state-p controller takes K, not Kp/KI")
    if spec.type == "state-pi" and "K" in kw:
        raise fail(where, p + "K", "a state-pi controller takes Kp and KI, not K")
    return spec


def _estimator(where: str, t: Mapping[str, Any]) -> EstimatorSpec:
    p = "estimator."
    check_keys(where, p, t, _ESTIMATOR_KEYS)
    kw: dict[str, Any] = {}
    if "type" in t:
        kw["type"] = choice(where, p + "type", t["type"], ESTIMATOR_TYPES)
    if "poles" in t:
        kw["poles"] = poles(where, p + "poles", t["poles"])
    for k in ("force_noise", "torque_noise", "actuator_noise"):
        if k in t:
            kw[k] = _bounded(where, p + k, number(where, p + k, t[k], nonneg=True),
                             SANITY_BOUND, "a standard deviation, SI; it is squared")
    return EstimatorSpec(**kw)


def _sensors(where: str, t: Mapping[str, Any], plant: PendulumParams) -> SensorSpec:
    p = "sensors."
    check_keys(where, p, t, _SENSOR_KEYS)
    kw: dict[str, Any] = {}
    if t.get("resolution") == "wire":
        kw["resolution"] = wire_resolution(plant.A_p)  # the DBC: the one source of the steps
        kw["wire"] = True
        if any(t.get("noise", (0.0,))):
            raise fail(where, p + "noise", "the wire sensors add no noise (the virtual "
                        "rig adds none); give numeric resolutions for a noisy model")
    elif "resolution" in t:
        if isinstance(t["resolution"], str):
            raise fail(where, p + "resolution",
                        f"must be \"wire\" or 3 numbers, got {t['resolution']!r}")
        kw["resolution"] = numbers(where, p + "resolution", t["resolution"], 3, nonneg=True)
    if "noise" in t:
        kw["noise"] = numbers(where, p + "noise", t["noise"], 3, nonneg=True)
    for k in ("resolution", "noise"):
        if k in kw and not kw.get("wire"):
            for i, (v, (b, why)) in enumerate(zip(kw[k], _channel_bounds(plant),
                                                  strict=True)):
                _bounded(where, f"{p}{k}[{i}]", v, b, why)
    if "seed" in t:
        s = t["seed"]
        if isinstance(s, bool) or not isinstance(s, int):
            raise fail(where, p + "seed", f"must be an integer, got {s!r}")
        kw["seed"] = s
    return SensorSpec(**kw)


def _plant(where: str, t: Mapping[str, Any], base: PendulumParams) -> PendulumParams:
    check_keys(where, "plant.", t, _PLANT_KEYS)
    if "set" in t:
        if not isinstance(t["set"], str) or t["set"] not in PARAMETER_SETS:
            raise fail(where, "plant.set", f"must be one of {tuple(PARAMETER_SETS)}, got "
                       f"{t['set']!r}")
        base = PARAMETER_SETS[t["set"]]
    kw: dict[str, Any] = {}
    for k, v in t.items():
        if k == "set":
            continue
        if k in TEXT_PARAMETERS:
            if not isinstance(v, str):
                raise fail(where, f"plant.{k}", f"must be a string, got {v!r}")
            kw[k] = v
        else:
            kw[k] = number(where, f"plant.{k}", v)
    try:
        return base.replace(**kw)
    except ParameterError as exc:
        raise fail(where, "plant", str(exc)) from None


#: the magnitude bound (SI) of values that have no physical bound of their own: initial
#: rates, process noises, disturbance amplitudes. Far beyond the rig (its slider moves at
#: most a few m/s, its force is ≈ 162 N); it keeps their squares (variances, energies) far
#: from float overflow, so 1e308 is a named error, not an OverflowError mid-run.
SANITY_BOUND = 1e6


def _bounded(where: str, key: str, v: float, bound: float, why: str) -> float:
    """``v`` if ``|v| <= bound``, else :class:`ScenarioError` naming the key and range."""
    if abs(v) > bound:
        raise fail(where, key, f"{v!r} is out of range: |value| <= {bound:.6g} ({why})")
    return v


def _channel_bounds(plant: PendulumParams) -> tuple[tuple[float, str], ...]:
    """The span of each measured channel y = [x, θ, F]: a quantisation step or a noise
    beyond it measures nothing (m, rad, N)."""
    return ((2 * plant.stroke, "the stroke's span, 2 x plant.stroke, m"),
            (2 * math.pi, "a full turn, rad"),
            (2 * plant.force_limit, "the force's span, 2 x A_p (p_s - p_0), N"))


def _initial(where: str, t: Mapping[str, Any], plant: PendulumParams) -> tuple[float, ...]:
    check_keys(where, "initial.", t, ("x0",))
    if "x0" not in t:
        return (0.0,) * 6
    x0 = numbers(where, "initial.x0", t["x0"], 6)
    bounds = ((plant.stroke, "the slider within the stroke, plant.stroke, m"),
              (SANITY_BOUND, "m/s"), (math.pi, "rad, half a turn"), (SANITY_BOUND, "rad/s"),
              (plant.force_limit, "the cylinder's force limit A_p (p_s - p_0), N"),
              (SANITY_BOUND, "N/s"))
    for i, (v, (b, why)) in enumerate(zip(x0, bounds, strict=True)):
        _bounded(where, f"initial.x0[{i}]", v, b, why)
    return x0


def _disturbances(where: str, v: Any, duration: float) -> tuple[Disturbance, ...]:
    if not isinstance(v, list):
        raise fail(where, "disturbances", "must be an array of tables ([[disturbances]])")
    out = []
    for i, d in enumerate(v):
        p = f"disturbances[{i}]."
        d = table(where, f"disturbances[{i}]", d)
        check_keys(where, p, d, ("kind", "t", "duration", "amplitude"))
        for k in ("kind", "t", "amplitude"):
            if k not in d:
                raise fail(where, p + k, "missing")
        dist = Disturbance(
            kind=cast(DisturbanceKind,
                      choice(where, p + "kind", d["kind"], DISTURBANCE_KINDS)),
            t=number(where, p + "t", d["t"], nonneg=True),
            duration=number(where, p + "duration", d.get("duration", 0.05), positive=True),
            amplitude=_bounded(where, p + "amplitude",
                               number(where, p + "amplitude", d["amplitude"]),
                               SANITY_BOUND, "N or N*m"))
        if dist.t >= duration:
            raise fail(where, p + "t", f"{dist.t} s is not inside the run (duration "
                        f"{duration} s)")
        out.append(dist)
    return tuple(out)


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    return {**base, **over}


def parse_scenario(data: Mapping[str, Any], *, name: str, source: str = "",
                   path: Path | None = None) -> Scenario:
    """A validated :class:`Scenario` from the parsed TOML table ``data``; errors name the
    scenario and, when read from a file, its path."""
    at = f" ({path})" if path is not None else ""
    where = repr(name) + at
    check_keys(where, "", data, _TOP_KEYS)
    nm = data.get("name", name)
    if not isinstance(nm, str) or not nm:
        raise fail(where, "name", f"must be a non-empty string, got {nm!r}")
    where = repr(nm) + at
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise fail(where, "description", f"must be a string, got {desc!r}")
    duration = number(where, "duration", data.get("duration", 10.0), positive=True)
    ts = number(where, "ts", data.get("ts", 1e-3), positive=True)
    if ts > duration:
        raise fail(where, "ts", f"{ts} s is longer than the duration {duration} s")
    if duration / ts > 5e6:
        raise fail(where, "duration", f"{duration / ts:.3g} steps is too many (max 5e6)")
    tables = {k: table(where, k, data.get(k, {}))
              for k in ("plant", "initial", "controller", "estimator", "sensors")}
    base_dist = data.get("disturbances", [])
    runs_raw = data.get("runs", [{}])
    if not isinstance(runs_raw, list) or not runs_raw:
        raise fail(where, "runs", "must be a non-empty array of tables ([[runs]])")
    runs = []
    labels = set()
    for i, r in enumerate(runs_raw):
        r = table(where, f"runs[{i}]", r)
        check_keys(where, f"runs[{i}].", r, _RUN_KEYS)
        label = r.get("label", nm if len(runs_raw) == 1 else f"run {i + 1}")
        if not isinstance(label, str) or not label:
            raise fail(where, f"runs[{i}].label", f"must be a non-empty string, got {label!r}")
        if label in labels:
            raise fail(where, f"runs[{i}].label", f"duplicate label {label!r}")
        labels.add(label)
        t = {k: _merge(tables[k], table(where, f"runs[{i}].{k}", r.get(k, {})))
             for k in tables}
        rwhere = where if len(runs_raw) == 1 else f"{where} run {label!r}"
        plant = _plant(rwhere, t["plant"], PendulumParams())
        x0 = _initial(rwhere, t["initial"], plant)
        runs.append(RunSpec(
            label=label, plant=plant,
            x0=(x0[0], x0[1], x0[2], x0[3], x0[4], x0[5]),
            controller=_controller(rwhere, t["controller"], plant),
            estimator=_estimator(rwhere, t["estimator"]),
            sensors=_sensors(rwhere, t["sensors"], plant),
            disturbances=_disturbances(rwhere, r.get("disturbances", base_dist), duration)))
    return Scenario(name=nm, description=desc, duration=duration, ts=ts, runs=tuple(runs),
                    source=source, path=path)
