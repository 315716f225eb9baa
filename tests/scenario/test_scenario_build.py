"""The one way a run is built (pendhil.scenario.build), the session buses and the CLI's
logging, against independent answers."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from pendhil import cli
from pendhil.can.contract import wire_resolution
from pendhil.can.faults import Fault
from pendhil.can.profiles import load_profile
from pendhil.hil.buses import SessionBuses, SessionClock
from pendhil.scenario import (
    DisturbanceSchedule,
    build_estimator,
    build_run,
    load_scenario,
    parse_scenario,
)
from pendhil.scenario.spec import Disturbance

PULSES = (Disturbance("torque", 1.0, 0.05, 0.01), Disturbance("force", 1.02, 0.1, -3.0),
          Disturbance("torque", 2.0, 0.5, -0.02), Disturbance("torque", 2.2, 0.1, 0.005))


def _direct(t: float) -> tuple[float, float]:
    """The pulses' sum at t, from their definition (on over [t0, t0 + duration))."""
    F = sum(d.amplitude for d in PULSES if d.kind == "force" and d.t <= t + 1e-12 < d.t
            + d.duration)
    tau = sum(d.amplitude for d in PULSES if d.kind == "torque" and d.t <= t + 1e-12 < d.t
              + d.duration)
    return F, tau


def test_schedule_is_the_sum_of_the_pulses_at_every_sample() -> None:
    sched = DisturbanceSchedule(PULSES)
    for k in range(3001):
        t = k * 1e-3
        assert sched.at(t) == pytest.approx(_direct(t), abs=1e-15), t


def test_schedule_next_change_walks_every_edge_once() -> None:
    sched = DisturbanceSchedule(PULSES)
    edges = sorted({0.0} | {d.t for d in PULSES} | {d.t + d.duration for d in PULSES})
    seen, t = [0.0], 0.0
    while math.isfinite(t := sched.next_change(t)):
        seen.append(t)
    assert seen == edges
    assert not DisturbanceSchedule(()) and sched.at(0.5) == (0.0, 0.0)


def test_over_can_a_full_state_scenario_runs_the_wire_kalman_filter() -> None:
    sc = parse_scenario({"estimator": {"type": "none"}}, name="full-state")
    run = sc.runs[0]
    assert build_estimator(run, sc.ts).estimator is None
    over = build_estimator(run, sc.ts, over_can=True)
    assert over.estimator is not None and over.resolution == wire_resolution(run.plant.A_p)
    assert "full state" in over.note
    # the filter's error dynamics are stable (|z| < 1)
    assert np.all(np.abs(over.estimator.error_poles) < 1.0)


def test_built_run_carries_the_metrics_options_and_metadata() -> None:
    sc = load_scenario("saturation")
    b = build_run(sc, sc.runs[0])
    assert b.metrics == {"u_limit": sc.runs[0].u_limit(),
                         "disturbance_times": [d.t for d in sc.runs[0].disturbances],
                         "x_stroke": sc.runs[0].plant.stroke}
    meta = b.metadata()
    assert meta["scenario"]["name"] == sc.name and meta["controller"] is b.gains


def test_session_buses_are_all_shut_down_once() -> None:
    clock = SessionClock()
    buses = SessionBuses(load_profile("virtual"), faults=[Fault("drop", "encoder", 0.0)],
                         clock=clock, rig_side=True)
    inner = buses.fault_bus.inner if buses.fault_bus is not None else None
    opened = [inner, buses.fault_bus, buses.rig]
    assert buses.control is buses.fault_bus and all(b is not None for b in opened)
    with buses:
        pass
    assert all(b._is_shutdown for b in opened)
    buses.close()  # idempotent


def test_cli_logging_shows_warnings_and_verbose_info(capsys) -> None:
    log = logging.getLogger("pendhil.test")
    saved = logging.getLogger("pendhil").level
    try:
        cli._configure_logging(0)
        cli._configure_logging(0)  # once: no second handler
        log.warning("w %d", 1)
        log.info("hidden")
        cli._configure_logging(1)
        log.info("shown")
    finally:
        logging.getLogger("pendhil").setLevel(saved)
    err = capsys.readouterr().err
    assert err.splitlines() == ["pendhil: warning: w 1", "pendhil: info: shown"]
