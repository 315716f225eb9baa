"""ros2/pendhil_msgs: the interface package, generated from the log schemas and matching.

The folder equals what ``python -m pendhil.log.export.ros2pkg`` generates (re-run it after a
schema change); rosbags' own .msg parser reads every file to the fields the reader's
dtypes have; the schemas a recorded session stores are these files, byte for byte.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from pendhil import cli
from pendhil.log import open_session
from pendhil.log.export.ros2pkg import PACKAGE, message_specs, package_files
from pendhil.log.mcap.ros2msg import ros2msg_dtype

ROOT = Path(__file__).resolve().parents[2] / "ros2" / PACKAGE


def test_the_folder_is_what_the_generator_writes():
    want = package_files()
    have = {str(p.relative_to(ROOT)): p.read_text() for p in ROOT.rglob("*") if p.is_file()}
    assert have == want


def test_package_xml_and_cmake_declare_an_interface_package():
    root = ET.fromstring((ROOT / "package.xml").read_text())
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == PACKAGE
    assert {e.text for e in root.findall("buildtool_depend")} == {
        "ament_cmake", "rosidl_default_generators"}
    assert root.findtext("member_of_group") == "rosidl_interface_packages"
    cmake = (ROOT / "CMakeLists.txt").read_text()
    listed = set(re.findall(r'"(msg/\w+\.msg)"', cmake))
    assert listed == {str(p.relative_to(ROOT)) for p in (ROOT / "msg").glob("*.msg")}
    assert f"project({PACKAGE})" in cmake and "rosidl_generate_interfaces" in cmake


def test_rosbags_parses_every_msg_file():
    typesys = pytest.importorskip("rosbags.typesys")
    for spec in message_specs():
        name = spec.schema_name
        text = (ROOT / "msg" / f"{name.rsplit('/', 1)[1]}.msg").read_text()
        types = typesys.get_types_from_msg(text, name)
        consts, fields = types[name]
        assert [f[0] for f in fields] == [f for f, _t in spec.fields]
        assert {c[0]: c[2] for c in consts} == {
            c: v for cs in spec.constants.values() for c, v in cs}
        dt = ros2msg_dtype(text)
        assert dt is not None and dt == spec.dtype


def test_a_session_stores_these_types(tmp_path):
    assert cli.main(["hil", "--lockstep", "--duration", "0.05", "--out", str(tmp_path)]) == 0
    (path,) = tmp_path.glob("*.mcap")
    s = open_session(path)
    for spec in message_specs():
        info = s.topics[spec.topic]
        assert info.schema_name == spec.schema_name
        text = (ROOT / "msg" / f"{spec.schema_name.rsplit('/', 1)[1]}.msg").read_text()
        assert s.schema_text(spec.topic) == text
