"""The topic table (pendhil.log.topics.TOPICS) is the one place a topic is defined: the
recorder's typed methods, the tick record, logs/README.md and the Foxglove layout agree
with it, and an entry that cannot work fails with an error that names its topic."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from pendhil.log import Recorder, open_session
from pendhil.log.export.layout import DISTURBANCES, UNPLOTTED, foxglove_layout
from pendhil.log.record.recorder import METHOD_PARAMS
from pendhil.log.record.ring import PAYLOAD, TICK_OFFSETS
from pendhil.log.topics import (
    DERIVED,
    EVENTS_TOPIC,
    RECORDED,
    TICK_TOPICS,
    TOPIC_BY_KEY,
    TOPICS,
    TopicSpec,
    TopicTableError,
    check_table,
    tick_layout,
)

ROOT = Path(__file__).resolve().parents[2]


def test_recorded_and_derived_partition_the_table() -> None:
    assert RECORDED + DERIVED == TOPICS
    assert [s.topic for s in DERIVED] == ["/rig/status"]
    assert TOPIC_BY_KEY["rig_status"].derived_from == "can"
    # tick membership is what the table says, in table order
    assert [s.key for s in TICK_TOPICS] == [s.key for s in TOPICS if s.tick]
    assert list(TICK_OFFSETS) == [s.key for s in TICK_TOPICS]
    assert "can" not in TICK_OFFSETS


def test_every_recorded_topic_has_a_typed_method_with_its_fields() -> None:
    """Recorder.<key> is declared (typed) for every recorded topic, with one parameter per
    field (CAN: dlc is len(data)); the generated closure has exactly that signature."""
    for spec in RECORDED:
        sig = inspect.signature(getattr(Recorder, spec.key))
        params = list(sig.parameters)[1:]
        assert tuple(params) == METHOD_PARAMS[spec.key]
        n = len(spec.fields) - (1 if spec.key == "can" else 0)
        assert len(params) == n, spec.topic
        hints = inspect.get_annotations(getattr(Recorder, spec.key))
        assert set(params) <= set(hints), f"{spec.key}: untyped parameters"
    for spec in DERIVED:
        assert not hasattr(Recorder, spec.key), f"{spec.topic} is derived, not recorded"


def test_generated_methods_match_their_declarations_and_record_the_fields(tmp_path) -> None:
    """Each instance method (a closure generated from the table) has the declared
    signature, and what it records reads back field by field in the table's order."""
    values = {"plant": (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0),
              "measurement": (0.5, 1.5, 2.5, 3.5, True),
              "estimate": (0.5, -1.0, -2.0, -3.0, -4.0, -5.0, -6.0),
              "controller": (0.5, 0.25, 0.125, -0.5, 3),
              "disturbance": (0.5, 2.0, 0.75),
              "timing": (0.5, 1e-4, 1e-3, 2e-4, False)}
    assert set(values) | {"can"} == {s.key for s in RECORDED}
    with Recorder.create(tmp_path, scenario="table", writer="thread") as rec:
        for spec in RECORDED:
            declared = inspect.signature(getattr(Recorder, spec.key))
            got = inspect.signature(getattr(rec, spec.key))
            assert list(got.parameters) == list(declared.parameters)[1:], spec.key
        for key, vals in values.items():
            getattr(rec, key)(*vals)
        rec.can(0.5, 0x123, b"\x01\x02\x03", True, 2)
    assert rec.path is not None
    s = open_session(rec.path)
    for key, vals in values.items():
        td = s.topic(key)
        names = [n for n, _ in TOPIC_BY_KEY[key].fields]
        assert [td[n][0].item() for n in names] == list(vals), key
    can = s.topic("can")
    assert (can["can_id"][0], can["dlc"][0], bool(can["rx"][0]), can["cls"][0]) == \
        (0x123, 3, True, 2)
    assert bytes(can["data"][0][:3]) == b"\x01\x02\x03"


def _spec(key: str, n: int, **kw: object) -> TopicSpec:
    fields = (("t", "float64"), *((f"v{j}", "float64") for j in range(n)))
    return TopicSpec(key, f"/test/{key}", f"pendhil_msgs/msg/T{key}", fields, "test",
                     **kw)  # type: ignore[arg-type]


def test_a_tick_topic_that_does_not_fit_names_itself() -> None:
    """The tick record of today's table has room for one more float64 at most; a topic
    that overflows it is named in the error (it used to be an assertion with no name)."""
    room = PAYLOAD + 8 - max(off + TOPIC_BY_KEY[k].size - (
        0 if TOPIC_BY_KEY[k].tick == "own_time" else 8) for k, off in TICK_OFFSETS.items())
    assert 0 <= room < 240
    big = _spec("big", room // 8 + 1, tick="fields")
    with pytest.raises(TopicTableError, match=r"topic /test/big does not fit in the tick"):
        tick_layout((*TICK_TOPICS, big), PAYLOAD)
    with pytest.raises(TopicTableError, match="/test/big"):
        check_table((*RECORDED, big, *DERIVED))
    # the same topic with its own slots is fine
    check_table((*RECORDED, big.replace(tick=""), *DERIVED))


@pytest.mark.parametrize(("table", "match"), [
    (lambda: (*RECORDED, *DERIVED, _spec("late", 1)), "/test/late: recorded topics come"),
    (lambda: (*RECORDED, _spec("d", 1, derived_from="nope")), "/test/d: derived from 'nope'"),
    (lambda: (*RECORDED, _spec("d", 1, derived_from="can", tick="fields")),
     "/test/d: a derived topic"),
    (lambda: (*RECORDED, _spec("huge", 40)), "/test/huge: its body"),
    (lambda: (*RECORDED, RECORDED[0]), "duplicate key 'plant'"),
])
def test_a_broken_table_entry_is_named(table, match) -> None:
    with pytest.raises(TopicTableError, match=match):
        check_table(table())


def test_every_topic_has_a_row_in_logs_readme() -> None:
    text = (ROOT / "logs" / "README.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(/[^`]+)` \| (.*) \|$", text, flags=re.M)
    documented = {topic: fields for topic, fields in rows}
    assert set(documented) == {s.topic for s in TOPICS} | {EVENTS_TOPIC}
    for spec in TOPICS:  # the row lists the fields in the table's order
        names = [n for n, _ in spec.fields]
        listed = documented[spec.topic].split(" (")[0].replace("[8]", "").split()
        assert listed == names, spec.topic


def _panel_topics(layout: dict) -> set[str]:
    out = set()
    for cfg in layout["configById"].values():
        for p in cfg.get("paths", []):
            out.add(p["value"].split(".")[0])
        for key in ("topicPath", "topicToRender"):
            if cfg.get(key):
                out.add(cfg[key])
    return out


def test_every_topic_has_a_panel_or_a_reason_in_the_layout() -> None:
    """foxglove_layout (what session_layout builds from a session) shows every topic of
    the table and /events, or says in UNPLOTTED why not."""
    layout = foxglove_layout(u_limit=2.0, stroke=0.4,
                             disturbs=tuple(f for f, _ in DISTURBANCES))
    shown = _panel_topics(layout)
    for topic in [s.topic for s in TOPICS] + [EVENTS_TOPIC]:
        assert topic in shown or UNPLOTTED.get(topic), f"{topic}: no panel and no reason"
    assert not set(UNPLOTTED) & shown
