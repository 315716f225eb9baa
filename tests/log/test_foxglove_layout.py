"""logs/foxglove-layout.json and ``pendhil log export --format foxglove``: a layout Foxglove
and Lichtblick import, built from the session, whose paths resolve in real sessions.

The layout is Foxglove's "Import layout" JSON (``configById``, ``layout`` — the mosaic tree
of panel ids — ``globalVariables``, ``userNodes``, ``playbackConfig``). Each panel config
is checked against the panel's config type in Foxglove's public source (the keys below are
transcribed from it, required and optional), and each path is resolved against the schemas
stored in a ``pendhil sim`` and a ``pendhil hil --lockstep`` session recorded here: the
topic exists and the field is in its schema. The enum test ports Foxglove's
``enumValuesByDatatypeAndField`` (``packages/studio-base/src/util/selectors.ts``): the
constants right before a field of their type name its values.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from pendhil import cli
from pendhil.can.contract import STATE_ACTIVE, STATE_FAULT, STATE_INIT, STATE_SAFE
from pendhil.can.e2e import FrameClass
from pendhil.log import open_session
from pendhil.log.export.layout import TITLE_KEYS, layout_text, session_layout
from pendhil.log.topics import LOG_SCHEMA_NAME

LAYOUT = Path(__file__).resolve().parents[2] / "logs" / "foxglove-layout.json"
#: topics only a session over the bus has
BUS_ONLY = {"/loop/timing", "/can/frames", "/rig/status"}

# Foxglove's config types (foxglove/studio, packages/studio-base/src/panels/…):
# Plot/config.ts PlotConfig and PlotPath (BasePlotPath & {...}); the PANEL_TITLE_CONFIG_KEY
# is "foxglovePanelTitle" (util/layout.ts), Lichtblick's "lichtblickPanelTitle".
PLOT_REQUIRED = {"paths", "showLegend", "legendDisplay", "showPlotValuesInLegend",
                 "showXAxisLabels", "showYAxisLabels", "isSynced", "xAxisVal",
                 "sidebarDimension"}
PLOT_OPTIONAL = {"minXValue", "maxXValue", "minYValue", "maxYValue", "xAxisPath",
                 "followingViewWidth", "showSidebar", "sidebarWidth", *TITLE_KEYS}
PLOT_PATH_REQUIRED = {"value", "enabled", "timestampMethod"}
PLOT_PATH_OPTIONAL = {"color", "label", "showLine", "lineSize"}
X_AXIS_VALS = {"timestamp", "index", "custom", "currentCustom"}
LEGEND_DISPLAYS = {"floating", "top", "left", "none"}
# StateTransitions/types.ts: StateTransitionConfig {paths, isSynced} (Lichtblick adds
# optional xAxisMaxValue, xAxisMinValue, xAxisRange, showPoints); StateTransitionPath
# {color?, value, label?, enabled?, timestampMethod}
ST_REQUIRED = {"paths", "isSynced"}
ST_OPTIONAL = {"xAxisMaxValue", "xAxisMinValue", "xAxisRange", "showPoints", *TITLE_KEYS}
ST_PATH_REQUIRED = {"value", "timestampMethod"}
ST_PATH_OPTIONAL = {"color", "label", "enabled"}
TIMESTAMP_METHODS = {"receiveTime", "headerStamp"}  # util/time.ts TimestampMethod
# Log/index.tsx Config {searchTerms, minLogLevel, topicToRender?} (panelType "RosOut");
# RawMessages/types.ts RawMessagesPanelConfig {diffEnabled, diffMethod, diffTopicPath,
# expansion?, showFullMessageForDiff, topicPath} (fontSize?: newer Foxglove, Lichtblick)
LOG_REQUIRED, LOG_OPTIONAL = {"searchTerms", "minLogLevel"}, {"topicToRender"}
RAW_REQUIRED = {"diffEnabled", "diffMethod", "diffTopicPath", "showFullMessageForDiff",
                "topicPath"}
RAW_OPTIONAL = {"expansion", "fontSize"}


def _tree_panels(node):
    if isinstance(node, str):
        return [node]
    assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
    return _tree_panels(node["first"]) + _tree_panels(node["second"])


def _check_keys(cfg, required, optional, what):
    assert required <= set(cfg), (what, required - set(cfg))
    assert set(cfg) <= required | optional, (what, set(cfg) - required - optional)


def _is_reference_line(value: str) -> bool:
    """Foxglove's isReferenceLinePlotPathType: !isNaN(parseFloat(value))."""
    try:
        float(value)
    except ValueError:
        return False
    return True


def _paths(layout):
    """(panel id, topic, field or None) for every message path of the layout."""
    out = []
    for pid, cfg in layout["configById"].items():
        kind = pid.split("!")[0]
        if kind in ("Plot", "StateTransitions"):
            for p in cfg["paths"]:
                if kind == "Plot" and _is_reference_line(p["value"]):
                    continue
                topic, field = p["value"].rsplit(".", 1)
                out.append((pid, topic, field))
        elif kind == "RosOut":  # Foxglove's Log panel keeps its legacy type name
            out.append((pid, cfg["topicToRender"], None))
        elif kind == "RawMessages":
            out.append((pid, cfg["topicPath"], None))
        else:
            raise AssertionError(f"unexpected panel {pid}")
    return out


def _scenario(d: Path, name: str, **replace: str) -> Path:
    text = (resources.files("pendhil.scenario") / "scenarios" / "default.toml").read_text()
    text = text.replace("duration = 8.0", "duration = 0.3", 1).replace("t = 4.0", "t = 0.1", 1)
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new, 1)
    path = d / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    d = tmp_path_factory.mktemp("layout")
    out = {}
    # a short default run with its torque pulse inside, and one pushing the slider with a
    # force pulse under a 1.5 V limit
    for name, repl in (("sim", {}), ("force", {'kind = "torque"': 'kind = "force"',
                                               "amplitude = 0.003": "amplitude = 4.0",
                                               'u_limit = "force"': "u_limit = 1.5"})):
        assert cli.main(["sim", "--scenario", str(_scenario(d, name, **repl)),
                         "--out", str(d / name), "--no-plot"]) == 0
        (out[name],) = (open_session(p) for p in (d / name).glob("*.mcap"))
    assert cli.main(["hil", "--lockstep", "--duration", "0.3", "--out", str(d / "hil")]) == 0
    (hil,) = (d / "hil").glob("*.mcap")
    out["hil"] = open_session(hil)
    return out


def test_layout_is_a_foxglove_layout():
    layout = json.loads(LAYOUT.read_text())
    assert set(layout) == {"configById", "layout", "globalVariables", "userNodes",
                           "playbackConfig"}
    panels = _tree_panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])  # each panel placed once
    kinds = {p.split("!")[0] for p in panels}
    assert kinds == {"Plot", "StateTransitions", "RosOut", "RawMessages"}
    for pid, cfg in layout["configById"].items():
        if pid.startswith("Plot!"):
            _check_keys(cfg, PLOT_REQUIRED, PLOT_OPTIONAL, pid)
            assert cfg["xAxisVal"] in X_AXIS_VALS and cfg["legendDisplay"] in LEGEND_DISPLAYS
            for p in cfg["paths"]:
                _check_keys(p, PLOT_PATH_REQUIRED, PLOT_PATH_OPTIONAL, pid)
                assert p["enabled"] is True and p["timestampMethod"] in TIMESTAMP_METHODS
        elif pid.startswith("StateTransitions!"):
            _check_keys(cfg, ST_REQUIRED, ST_OPTIONAL, pid)
            for p in cfg["paths"]:
                _check_keys(p, ST_PATH_REQUIRED, ST_PATH_OPTIONAL, pid)
                assert p["timestampMethod"] in TIMESTAMP_METHODS
        elif pid.startswith("RosOut!"):
            _check_keys(cfg, LOG_REQUIRED, LOG_OPTIONAL, pid)
        elif pid.startswith("RawMessages!"):
            _check_keys(cfg, RAW_REQUIRED, RAW_OPTIONAL, pid)
            assert cfg["diffMethod"] in ("custom", "previous message")
        if pid.startswith(("Plot!", "StateTransitions!")):
            # Foxglove reads foxglovePanelTitle, Lichtblick lichtblickPanelTitle
            assert cfg["foxglovePanelTitle"] == cfg["lichtblickPanelTitle"] != ""
    values = {p["value"] for c in layout["configById"].values() for p in c.get("paths", [])}
    for want in ("/plant/state.theta", "/estimate.theta", "/plant/state.x", "/estimate.x",
                 "/controller.u_req", "/controller.u_applied", "/plant/state.force",
                 "/plant/state.p_a", "/plant/state.p_b", "/loop/timing.lateness",
                 "/disturbance.tau_dist"):
        assert want in values
    st = layout["configById"]["StateTransitions!rig"]["paths"]
    assert "/rig/status.state" in {p["value"] for p in st}


def test_checked_in_layout_is_the_default_sessions(sessions):
    """logs/foxglove-layout.json is what the default scenario's session gives: its force
    limit (2.6087 V, the metadata's u_limit), its ±0.25 m end stops and its torque pulse
    (tau_dist only: the scenario never moves f_dist)."""
    s = sessions["sim"]
    assert layout_text(session_layout(s)) == LAYOUT.read_text()
    u_limit = float(s.metadata["controller"]["u_limit"])
    plot_u = json.loads(LAYOUT.read_text())["configById"]["Plot!u"]["paths"]
    lines = sorted(float(p["value"]) for p in plot_u if _is_reference_line(p["value"]))
    assert lines == pytest.approx([-u_limit, u_limit], rel=1e-4)
    assert u_limit == pytest.approx(2.6087, rel=1e-4)


def test_layout_follows_the_session(sessions, tmp_path):
    """A force pulse under a 1.5 V limit: the layout plots f_dist (not tau_dist) and draws
    ±1.5 V; ``pendhil log export --format foxglove`` writes that layout."""
    s = sessions["force"]
    out = tmp_path / "layout.json"
    assert cli.main(["log", "export", str(s.path), "--format", "foxglove",
                     "--out", str(out)]) == 0
    layout = json.loads(out.read_text())
    assert layout == session_layout(s)
    cfg = layout["configById"]
    assert [p["value"] for p in cfg["Plot!disturbance"]["paths"]] == ["/disturbance.f_dist"]
    lines = [p["value"] for p in cfg["Plot!u"]["paths"] if _is_reference_line(p["value"])]
    assert lines == ["1.5", "-1.5"]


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


def test_disturbance_plots_as_it_acted(sessions):
    """/disturbance is stored as steps: joining its samples with straight lines (what
    Foxglove's Plot draws) gives, at every plant sample, the torque the scenario applied
    there — 3 mN·m on [0.1, 0.15) s, 0 elsewhere — and the line reaches the run's end."""
    s = sessions["sim"]
    d = s.topic("disturbance")
    assert np.all(np.diff(d.t) >= 0)
    t = s.topic("plant").t
    mid = (t[:-1] + t[1:]) / 2  # between samples: never on an edge
    want = np.where((mid >= 0.1) & (mid < 0.15), 0.003, 0.0)
    np.testing.assert_array_equal(np.interp(mid, d.t, d["tau_dist"]), want)
    np.testing.assert_array_equal(np.interp(mid, d.t, d["f_dist"]), 0.0)
    assert d.t[-1] == pytest.approx(t[-1])
    # each edge is two samples at its time: the value held until then, then the new one
    edges = np.flatnonzero(np.diff(d["tau_dist"]) != 0)
    assert len(edges) == 2
    for k in edges:
        assert d.t[k] == d.t[k + 1]


def _enum_values(msgdef: str) -> dict[str, dict[int, str]]:
    """Foxglove's enumValuesByDatatypeAndField for one ros2msg definition (its main
    message): a run of constants of one type names the values of the next field."""
    out: dict[str, dict[int, str]] = {}
    constants: dict[int, str] = {}
    last_type = None
    for raw in msgdef.split("\n"):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        typ, rest = line.split(None, 1)
        if last_type is not None and typ != last_type:
            constants, last_type = {}, None
        if "=" in rest:
            name, value = (x.strip() for x in rest.split("=", 1))
            last_type = typ
            constants[int(value)] = ("<multiple constants match>"
                                     if int(value) in constants else name)
            continue
        if constants:
            out[rest] = constants
        constants = {}
    return out


def test_states_by_name(sessions):
    """The schemas stored in a HIL session name the rig's state and the frames' E2E class
    the way Foxglove reads them (the DBC's State values, pendhil.can.e2e.FrameClass)."""
    s = sessions["hil"]
    status = _enum_values(s.schema_text("/rig/status"))
    assert status["state"] == {STATE_INIT: "STATE_INIT", STATE_SAFE: "STATE_SAFE",
                               STATE_ACTIVE: "STATE_ACTIVE", STATE_FAULT: "STATE_FAULT"}
    want_cls = {int(c): f"CLS_{c.name}" for c in FrameClass}
    assert status["cls"] == want_cls
    assert _enum_values(s.schema_text("/can/frames"))["cls"] == want_cls
    states = set(s.topic("/rig/status")["state"].tolist())
    assert STATE_ACTIVE in states and states <= set(status["state"])
    from pendhil import loop
    flags = _enum_values(s.schema_text("/controller"))["flags"]
    assert flags == {getattr(loop, n): n for n in dir(loop) if n.startswith("FLAG_")}
