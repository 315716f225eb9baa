"""ROS 2 tooling: rosbags refuses pendhil's own files and reads the ``ros2`` export."""

from __future__ import annotations

import json

import pytest

from pendhil import cli
from pendhil.log import open_session


def _rosbags():
    """rosbags.highlevel, ROS 2 tooling's reader (the oracle; the test extra installs it):
    a test without it skips."""
    return pytest.importorskip("rosbags.highlevel")


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    d = tmp_path_factory.mktemp("ros2")
    assert cli.main(["hil", "--lockstep", "--duration", "0.2", "--out", str(d),
                     "--fault", "silence:valve@0.1"]) in (0, 1)
    (path,) = d.glob("*.mcap")
    return path


def test_rosbags_refuses_the_native_file(session):
    """Why the export exists: the native profile is "pendhil" with JSON events."""
    rb = _rosbags()
    with pytest.raises(rb.AnyReaderError, match="Profile is not ros2"):
        with rb.AnyReader([session]):
            pass


def test_rosbags_reads_every_message_of_the_ros2_export(session, tmp_path):
    rb = _rosbags()
    out = tmp_path / "bag"
    assert cli.main(["log", "export", str(session), "--format", "ros2", "--out",
                     str(out)]) == 0
    s = open_session(session)
    with rb.AnyReader([out]) as r:
        conns = {c.topic: c for c in r.connections}
        assert {t for t, i in s.topics.items() if i.count} | {"/from_can_bus",
                                                             "/to_can_bus"} == set(conns)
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


def test_the_bag_is_a_rosbag2_directory_with_the_session(session, tmp_path):
    """rosbags' writer made it: metadata.yaml lists every topic with its type, hash and
    count; custom_data keeps the metadata records and the attachments; the bus is also
    can_msgs/msg/Frame on ros2_socketcan's topics, frame for frame."""
    rb = _rosbags()
    import yaml

    out = tmp_path / "bag"
    assert cli.main(["log", "export", str(session), "--format", "ros2", "--out",
                     str(out)]) == 0
    s = open_session(session)
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap" and info["version"] == 9
    counts = {t["topic_metadata"]["name"]: (t["topic_metadata"]["type"], t["message_count"])
              for t in info["topics_with_message_count"]}
    for topic, ti in s.topics.items():
        if ti.count and ti.fixed_size:
            assert counts[topic] == (ti.schema_name, ti.count)
    custom = info["custom_data"]
    assert json.loads(custom["pendhil.controller"]) == s.metadata["controller"]
    for name, data in s.attachments.items():
        assert custom[f"attachment:{name}"].encode() == data
    f = s.topic("can")
    with rb.AnyReader([out]) as r:
        conns = {c.topic: c for c in r.connections}
        assert conns["/from_can_bus"].msgtype == "can_msgs/msg/Frame"
        rx = [r.deserialize(raw, c.msgtype)
              for c, _t, raw in r.messages(connections=[conns["/from_can_bus"]])]
        tx = [r.deserialize(raw, c.msgtype)
              for c, _t, raw in r.messages(connections=[conns["/to_can_bus"]])]
    assert len(rx) + len(tx) == len(f)
    sel = f["rx"].astype(bool)
    assert [m.id for m in rx] == f["can_id"][sel].tolist()
    assert [bytes(m.data[:m.dlc]) for m in tx] == [
        bytes(d[:n]) for d, n in zip(f["data"][~sel], f["dlc"][~sel], strict=True)]
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in rx]
    assert stamps == f.log_time[sel].tolist()
