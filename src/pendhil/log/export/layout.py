"""The Foxglove layout of a session, built from what the session holds.

``session_layout(session)`` is the layout Foxglove (and Lichtblick) import
(*Layouts → Import from file…*): ``configById`` (panel id ``Type!name`` → its config),
``layout`` (the mosaic tree of panel ids), ``globalVariables``, ``userNodes``,
``playbackConfig``. Each panel config follows the panel's config type in Foxglove's public
source (``packages/studio-base/src/panels/Plot/config.ts`` ``PlotConfig``,
``StateTransitions/types.ts`` ``StateTransitionConfig``; the Log panel's legacy type name
``RosOut``), which ``tests/log/test_foxglove_layout.py`` checks. A panel's title is under
both ``foxglovePanelTitle`` (Foxglove's key) and ``lichtblickPanelTitle`` (Lichtblick's).

What comes from the session:

- the u limits: ``controller.u_limit`` of the metadata (V relative to neutral; the force
  limit of the scenario, ≈ ±2.6087 V in the default one); none when the session has none;
- the x lines: the end stops at ±``plant.stroke`` (m);
- the disturbance plot: the ``/disturbance`` fields the session actually moves
  (``f_dist`` in N, ``tau_dist`` in N·m; a scenario without disturbances plots both at 0).
  The topic is stored as steps (:mod:`pendhil.log.record.steps`), so the plot shows a pulse as it
  acted.

States by name: the StateTransitions panel shows ``/rig/status.state`` (the schema's
constants ``STATE_INIT`` … ``STATE_FAULT`` name the values), the E2E class of each status
frame and the rig's fault flags. ``logs/foxglove-layout.json`` is this layout for the
default scenario (the test rebuilds it from a recorded session and compares).
"""

from __future__ import annotations

import json
import math
from typing import Any

from ..mcap.reader import Session

TITLE_KEYS = ("foxglovePanelTitle", "lichtblickPanelTitle")
DISTURBANCES = (("f_dist", "F_dist [N]"), ("tau_dist", "tau_dist [N*m]"))
#: topics of :data:`pendhil.log.topics.TOPICS` the layout has no panel for → why (none
#: today: every topic is shown; tests/log/test_topic_table.py holds a new topic to a panel
#: or an entry here)
UNPLOTTED: dict[str, str] = {}


def _path(value: str, label: str) -> dict[str, Any]:
    return {"value": value, "enabled": True, "timestampMethod": "receiveTime", "label": label}


def _titled(cfg: dict[str, Any], title: str) -> dict[str, Any]:
    for key in TITLE_KEYS:
        cfg[key] = title
    return cfg


def _plot(title: str, paths: list[dict[str, Any]]) -> dict[str, Any]:
    return _titled({"paths": paths, "showLegend": True, "legendDisplay": "floating",
                    "showPlotValuesInLegend": False, "showXAxisLabels": True,
                    "showYAxisLabels": True, "isSynced": True, "xAxisVal": "timestamp",
                    "sidebarDimension": 240}, title)


def _lines(value: float | None, what: str, unit: str) -> list[dict[str, Any]]:
    if value is None or not math.isfinite(value):
        return []
    text = f"{value:.5g}"
    return [_path(text, f"{what} +{text} {unit}"), _path(f"-{text}", f"{what} -{text} {unit}")]


def _split(a: Any, b: Any, direction: str, pct: int) -> dict[str, Any]:
    return {"first": a, "second": b, "direction": direction, "splitPercentage": pct}


def foxglove_layout(*, u_limit: float | None, stroke: float | None,
                    disturbs: tuple[str, ...]) -> dict[str, Any]:
    """The layout for limits ``u_limit`` (V), ``stroke`` (m) and the disturbance fields
    ``disturbs`` (names in :data:`DISTURBANCES`)."""
    labels = dict(DISTURBANCES)
    dist = [_path(f"/disturbance.{f}", labels[f]) for f in disturbs]
    cfg: dict[str, Any] = {
        "Plot!theta": _plot("theta and theta-hat [rad]", [
            _path("/plant/state.theta", "theta (plant)"),
            _path("/estimate.theta", "theta-hat (estimate)"),
            _path("/measurement.theta", "theta measured")]),
        "Plot!x": _plot("x and x-hat [m]", [
            _path("/plant/state.x", "x (plant)"), _path("/estimate.x", "x-hat (estimate)"),
            _path("/measurement.x", "x measured"), *_lines(stroke, "end stop", "m")]),
        "Plot!u": _plot("u requested / applied [V rel. neutral]", [
            _path("/controller.u_req", "u requested"),
            _path("/controller.u_applied", "u applied"),
            _path("/controller.w", "w (integrator)"), *_lines(u_limit, "u limit", "V")]),
        "Plot!force": _plot("F [N]", [
            _path("/plant/state.force", "F (plant)"),
            _path("/estimate.force", "F-hat (estimate)"),
            _path("/measurement.force", "F measured")]),
        "Plot!disturbance": _plot(
            "disturbance: " + ", ".join(labels[f] for f in disturbs), dist),
        "Plot!pressure": _plot("p_A, p_B [Pa]", [
            _path("/plant/state.p_a", "p_A"), _path("/plant/state.p_b", "p_B")]),
        "Plot!timing": _plot("loop timing [s] (HIL)", [
            _path("/loop/timing.lateness", "lateness"),
            _path("/loop/timing.latency", "sensor-to-command latency"),
            _path("/loop/timing.cycle", "cycle")]),
        "Plot!rig": _plot("rig: valve applied [V abs]", [
            _path("/rig/status.valve_applied", "valve applied")]),
        "StateTransitions!rig": _titled({"paths": [
            _path("/rig/status.state", "rig state"),
            _path("/rig/status.cls", "status frame E2E class"),
            _path("/rig/status.cmd_timeout", "CmdTimeout"),
            _path("/rig/status.cmd_e2e_error", "CmdE2EError"),
            _path("/rig/status.sensor_fault", "SensorFault"),
            _path("/rig/status.end_stop_neg", "EndStopNeg"),
            _path("/rig/status.end_stop_pos", "EndStopPos")], "isSynced": True},
            "rig states (HIL)"),
        "RosOut!events": {"searchTerms": [], "minLogLevel": 1, "topicToRender": "/events"},
        "RawMessages!can": {"topicPath": "/can/frames", "diffEnabled": False,
                            "diffMethod": "custom", "diffTopicPath": "",
                            "showFullMessageForDiff": False, "expansion": "all",
                            "fontSize": None},
    }
    layout = _split(
        _split(_split(_split("Plot!theta", "Plot!x", "column", 50),
                      _split("Plot!u", "Plot!force", "column", 50), "column", 50),
               _split(_split("Plot!disturbance", "Plot!pressure", "column", 50),
                      _split(_split("Plot!timing", "Plot!rig", "column", 50),
                             "StateTransitions!rig", "column", 50), "column", 50),
               "row", 60),
        _split("RosOut!events", "RawMessages!can", "column", 50), "row", 70)
    return {"configById": cfg, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1}, "layout": layout}


def _meta_float(s: Session, record: str, key: str) -> float | None:
    v = s.meta(record, key)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return None


def disturbed_fields(s: Session) -> tuple[str, ...]:
    """The ``/disturbance`` fields that are non-zero somewhere in ``s`` (all of them when
    none is, or the session has no disturbance messages)."""
    names = tuple(f for f, _label in DISTURBANCES)
    if not s.has("disturbance"):
        return names
    d = s.topic("disturbance")
    moved = tuple(f for f in names if f in d.fields and bool((d[f] != 0).any()))
    return moved or names


def session_layout(s: Session) -> dict[str, Any]:
    """The layout for session ``s``: its u limit, stroke and disturbed fields."""
    return foxglove_layout(u_limit=_meta_float(s, "controller", "u_limit"),
                           stroke=_meta_float(s, "plant", "stroke"),
                           disturbs=disturbed_fields(s))


def layout_text(layout: dict[str, Any]) -> str:
    """The layout as the JSON text written to a file (2-space indent, a final newline)."""
    return json.dumps(layout, indent=2, ensure_ascii=False) + "\n"
