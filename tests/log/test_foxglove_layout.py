"""logs/foxglove-layout.json: every panel's message path resolves in real sessions.

The layout is Foxglove's "Import layout" JSON (``configById``, ``layout`` — the mosaic tree
of panel ids — ``globalVariables``, ``userNodes``, ``playbackConfig``). Each path is
resolved against the schemas stored in a ``pendhil sim`` and a ``pendhil hil --lockstep``
session recorded here: the topic exists and the field is in its schema.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import pytest

from pendhil import cli
from pendhil.log import open_session
from pendhil.log.schemas import LOG_SCHEMA_NAME

LAYOUT = Path(__file__).resolve().parents[2] / "logs" / "foxglove-layout.json"
#: topics only a session over the bus has
BUS_ONLY = {"/loop/timing", "/can/frames", "/rig/status"}


def _tree_panels(node):
    if isinstance(node, str):
        return [node]
    assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
    return _tree_panels(node["first"]) + _tree_panels(node["second"])


def _paths(layout):
    """(panel id, topic, field or None) for every message path of the layout."""
    out = []
    for pid, cfg in layout["configById"].items():
        kind = pid.split("!")[0]
        if kind == "Plot":
            for p in cfg["paths"]:
                assert p["enabled"] and p["timestampMethod"] == "receiveTime"
                try:
                    float(p["value"])  # a reference line (a number), not a path
                    continue
                except ValueError:
                    topic, field = p["value"].rsplit(".", 1)
                    out.append((pid, topic, field))
        elif kind == "RosOut":  # Foxglove's Log panel keeps its legacy type name
            out.append((pid, cfg["topicToRender"], None))
        elif kind == "RawMessages":
            out.append((pid, cfg["topicPath"], None))
        else:
            raise AssertionError(f"unexpected panel {pid}")
    return out


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    d = tmp_path_factory.mktemp("layout")
    text = (resources.files("pendhil.scenario") / "scenarios" / "default.toml").read_text()
    short = d / "short.toml"
    short.write_text(text.replace("duration = 8.0", "duration = 0.3", 1).replace(
        "t = 4.0", "t = 0.1", 1))  # a short run with its disturbance inside
    assert cli.main(["sim", "--scenario", str(short), "--out", str(d / "sim"),
                     "--no-plot"]) == 0
    assert cli.main(["hil", "--lockstep", "--duration", "0.3", "--out", str(d / "hil")]) == 0
    (sim,) = (d / "sim").glob("*.mcap")
    (hil,) = (d / "hil").glob("*.mcap")
    return {"sim": open_session(sim), "hil": open_session(hil)}


def test_layout_is_a_foxglove_layout():
    layout = json.loads(LAYOUT.read_text())
    assert set(layout) == {"configById", "layout", "globalVariables", "userNodes",
                           "playbackConfig"}
    panels = _tree_panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])  # each panel placed once
    kinds = {p.split("!")[0] for p in panels}
    assert kinds == {"Plot", "RosOut", "RawMessages"}
    for pid, cfg in layout["configById"].items():
        if pid.startswith("Plot!"):
            assert cfg["xAxisVal"] == "timestamp" and cfg["legendDisplay"] in (
                "floating", "top", "left", "none")
    values = {p["value"] for c in layout["configById"].values() for p in c.get("paths", [])}
    for want in ("/plant/state.theta", "/estimate.theta", "/plant/state.x", "/estimate.x",
                 "/controller.u_req", "/controller.u_applied", "/plant/state.force",
                 "/plant/state.p_a", "/plant/state.p_b", "/loop/timing.lateness"):
        assert want in values
    assert {"2.6087", "-2.6087"} <= values  # u's limits (the default scenario's force
    # limit, 2.6087 V) as reference lines


@pytest.mark.parametrize("kind", ["sim", "hil"])
def test_every_path_resolves_in_a_real_session(sessions, kind):
    """Each path's topic is a channel of the session and its field is in the schema the
    file stores; the topics have messages, except the bus's in a co-simulation and the
    loop timing in lock-step (a real-time measurement: ``pendhil hil`` without
    ``--lockstep`` records it)."""
    s = sessions[kind]
    layout = json.loads(LAYOUT.read_text())
    empty = BUS_ONLY if kind == "sim" else {"/loop/timing"}
    for pid, topic, field in _paths(layout):
        assert topic in s.topics, (pid, topic)
        assert s.has(topic) == (topic not in empty), (pid, topic)
        info = s.topics[topic]
        if field is None:
            if pid.startswith("RosOut!"):
                assert info.schema_name == LOG_SCHEMA_NAME
            continue
        assert field in s.fields(topic), (pid, topic, field)
