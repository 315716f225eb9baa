"""``topic_name``: the one resolution of a topic given by key or by MCAP name, used by the
session reader and ``pendhil log export --topic`` (the CLI's use: tests/test_cli_options.py)."""

from __future__ import annotations

from pendhil.log.topics import TOPICS, topic_name


def test_every_key_names_its_topic_and_every_name_itself() -> None:
    assert topic_name("plant") == "/plant/state"
    for spec in TOPICS:
        assert topic_name(spec.key) == spec.topic
        assert topic_name(spec.topic) == spec.topic


def test_an_unknown_topic_is_left_as_given() -> None:
    assert topic_name("/nothing") == "/nothing"
    assert topic_name("") == ""
