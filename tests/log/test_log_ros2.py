"""ROS 2 tooling: rosbags refuses pendhil's own files and reads the ``ros2`` export."""

from __future__ import annotations

import pytest

from pendhil import cli
from pendhil.log import open_session

rosbags = pytest.importorskip("rosbags")  # the test extra installs it
from rosbags.highlevel import AnyReader, AnyReaderError  # noqa: E402


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    d = tmp_path_factory.mktemp("ros2")
    assert cli.main(["hil", "--lockstep", "--duration", "0.2", "--out", str(d),
                     "--fault", "silence:valve@0.1"]) in (0, 1)
    (path,) = d.glob("*.mcap")
    return path


def test_rosbags_refuses_the_native_file(session):
    """Why the export exists: the native profile is "pendhil" with JSON events."""
    with pytest.raises(AnyReaderError, match="Profile is not ros2"):
        with AnyReader([session]):
            pass


def test_rosbags_reads_every_message_of_the_ros2_export(session, tmp_path):
    out = tmp_path / "bag.mcap"
    assert cli.main(["log", "export", str(session), "--format", "ros2", "--out",
                     str(out)]) == 0
    s = open_session(session)
    with AnyReader([out]) as r:
        conns = {c.topic: c for c in r.connections}
        assert {t for t, i in s.topics.items() if i.count} == set(conns)
        assert conns["/events"].msgtype == "rcl_interfaces/msg/Log"
        for topic in ("/plant/state", "/estimate", "/can/frames", "/rig/status"):
            td = s.topic(topic)
            got = [r.deserialize(raw, c.msgtype)
                   for c, _t, raw in r.messages(connections=[conns[topic]])]
            assert len(got) == len(td)
            for name in td.fields:
                want = td[name]
                vals = [getattr(m, name) for m in got]
                if want.ndim == 2:
                    assert [list(v) for v in vals] == want.tolist(), (topic, name)
                else:
                    assert vals == want.tolist(), (topic, name)
        events = [(t, r.deserialize(raw, c.msgtype))
                  for c, t, raw in r.messages(connections=[conns["/events"]])]
    want = s.events()
    assert [m.msg for _t, m in events] == [e["message"] for e in want]
    assert [m.name for _t, m in events] == [e["name"] for e in want]
    assert [(m.file, m.line) for _t, m in events] == [(e["file"], e["line"]) for e in want]
    levels = {"info": 20, "warning": 30, "error": 40}
    assert [m.level for _t, m in events] == [levels[e["level"]] for e in want]
    assert any(m.level == 40 and m.name.startswith("safety.") for _t, m in events)
    assert [t for t, _m in events] == [s.start_ns + round(e["t"] * 1e9) for e in want]
