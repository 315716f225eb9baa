"""Scenario files the tests and benchmarks write: the HIL test scenario and the default
scenario made long."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_TOML = ROOT / "src" / "pendhil" / "scenario" / "scenarios" / "default.toml"

#: A state feedback that balances the FMU over the bus without saturating, from 5 mrad
#: (viscous friction: no stick-slip, so two runs that differ only by sensor quantisation
#: stay close). ``{name}`` and ``{duration}`` (s) are filled in by `hil_scenario_text`.
HIL_SCENARIO = """
name = "{name}"
description = "state-P (Ackermann, discrete) that balances the FMU from 5 mrad"
duration = {duration!r}
ts = 0.001
[plant]
friction = "viscous"
[initial]
x0 = [0.0, 0.0, 0.005, 0.0, 0.0, 0.0]
[controller]
type = "state-p"
poles = [-6, -7, -8, -9, -25, -30]
design = "discrete"
u_limit = "force"
[estimator]
type = "kalman"
"""


def hil_scenario_text(name: str, duration: float, *, wire_sensors: bool = True) -> str:
    """The HIL test scenario named ``name``, ``duration`` s long. ``wire_sensors``: its
    sensors quantised at the wire's steps of y = [x, θ, F] (the nominal plant's), so
    that a co-simulation of it sees what the HIL loop reads from the bus."""
    text = HIL_SCENARIO.format(name=name, duration=float(duration))
    if wire_sensors:
        from pendhil.can.contract import wire_resolution
        from pendhil.plant import PendulumParams

        q = wire_resolution(PendulumParams().A_p)
        text += f"[sensors]\nresolution = [{q[0]!r}, {q[1]!r}, {q[2]!r}]\n"
    return text


def hil_scenario(where: Path, name: str, duration: float, *,
                 wire_sensors: bool = True) -> Path:
    """Write `hil_scenario_text` to ``where / f"{name}.toml"``; its path."""
    path = where / f"{name}.toml"
    path.write_text(hil_scenario_text(name, duration, wire_sensors=wire_sensors))
    return path


def long_scenario(where: Path, duration: float = 4000.0) -> Path:
    """The shipped default scenario lasting ``duration`` s (by default long enough never
    to end by itself in a test), written to ``where / "long.toml"``."""
    lines = [f"duration = {duration!r}" if ln.startswith("duration =") else ln
             for ln in DEFAULT_TOML.read_text().splitlines()]
    path = where / "long.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


#: a tiny sweep of short runs of the default scenario (8 rows: a grid of design × delay, two
#: random samples of the slider's mass and the angle noise), shared by the sweep and
#: native-loop tests
TINY_SWEEP = """
name = "tiny"
scenario = "default"
seed = 11
samples = 2
[set]
duration = 0.6
"disturbances.0.t" = 0.3
"sensors.resolution" = [1e-5, 1.6e-4, 5e-3]
[grid]
design = ["integrate:0", "ackermann"]
delay = [0, 1]
[random]
"plant.m_s" = { dist = "uniform", rel = 0.2 }
"sensors.noise.theta" = { dist = "log-uniform", low = 1e-5, high = 1e-3 }
"""
