"""A session's topics as tables that keep what pendhil knows: units, metadata, the cycle.

Tables
    ``topic_table(s, topic)``: one topic, a row per message (:meth:`TopicData.columns`:
    ``t`` in s, the fields, a fixed array ``data[8]`` as ``data_0`` … ``data_7``,
    ``log_time`` in Unix ns). The loop's per-tick topics (``/measurement``, ``/estimate``,
    ``/controller``) also get ``cycle``: the control tick that recorded the message, 0 for
    the first. The loop records them in ONE record per tick (:meth:`Recorder.tick_writer`),
    so the k-th message of each is tick k — also in real time, where ``/measurement``'s
    ``t`` is when the rig sampled it and differs from the tick's: join on ``cycle``, not
    on ``t``. ``topic_table(s, "/events")``: the events (t, log_time, level, name,
    message, file, line).

    ``session_table(s)`` (``--topic session``): one row per control tick (``/controller``),
    keyed by ``cycle``, with ``t`` (the tick time, s) and ``log_time``, then every field of
    the other topics as ``<key>_<field>`` (``measurement_x``, ``plant_theta`` …):
    ``/measurement`` and ``/estimate`` joined on the cycle (exactly); ``/plant/state`` on
    the cycle when it was recorded with the tick (same count and the same ``t``: a
    co-simulation), otherwise, like ``/disturbance``, ``/loop/timing`` and ``/rig/status``,
    as of the tick: the last message with ``t`` ≤ the tick's ``t`` (the value that acted
    then; NaN, or 0 for integer fields, before the first). ``/can/frames`` (several a tick)
    is not joined.

Units and metadata
    Units come from the schema stored in the file (the ``# unit`` comments of the ros2msg
    schema: ``m``, ``rad``, ``V``, ``N*m`` …), ``t`` is s and ``log_time`` ns since the Unix
    epoch. Parquet: each field's metadata holds ``unit`` (when it has one) and
    ``description``; the schema metadata holds ``pendhil.topic``, ``pendhil.source`` (the
    session file's name), ``pendhil.schema`` (the ros2msg text) and ``pendhil.metadata``
    (every metadata record of the session as JSON: scenario, plant, controller gains at
    full precision …). CSV: the same in a W3C CSV on the Web sidecar
    ``NAME.csv-metadata.json`` (``tableSchema.columns``: name, datatype, ``schema:unitText``;
    ``notes``: topic, source, metadata), the file's name the standard's (csvw-readers find
    it); the CSV itself stays a plain header row + data that every reader takes.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LogError
from ..mcap.reader import Session, TopicData
from ..mcap.ros2msg import ros2msg_units
from ..topics import EVENTS_TOPIC, TOPIC_BY_KEY

#: the loop's per-tick topics: one message each per control tick (the ``cycle`` key)
CYCLE_TOPICS = ("measurement", "estimate", "controller")
#: the whole-session table's name (``--topic session``)
SESSION_TABLE = "session"
TABLE_FORMATS = ("parquet", "csv")
_KEY_BY_TOPIC = {spec.topic: key for key, spec in TOPIC_BY_KEY.items()}
_ASOF = ("disturbance", "timing", "rig_status")


class Table:
    """Columns (name → 1-D array), their units and the table's metadata."""

    def __init__(self, name: str, columns: dict[str, np.ndarray], units: dict[str, str],
                 descriptions: dict[str, str], meta: dict[str, str]) -> None:
        self.name = name
        self.columns = columns
        self.units = units
        self.descriptions = descriptions
        self.meta = meta

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


def _units(s: Session, topic: str, td: TopicData) -> dict[str, str]:
    units = {"t": "s", "log_time": "ns since the Unix epoch"}
    for field, unit in ros2msg_units(s.schema_text(topic)).items():
        if field in td.fields:
            units[field] = unit
    return units


def _base_meta(s: Session, topic: str) -> dict[str, str]:
    return {"pendhil.topic": topic, "pendhil.source": s.path.name,
            "pendhil.schema": s.schema_text(topic) if topic.startswith("/") else "",
            "pendhil.metadata": json.dumps(s.metadata)}


def _desc(topic: str) -> dict[str, str]:
    return {"t": f"sample time on the session clock ({topic})",
            "log_time": "MCAP log time (session start + t)",
            "cycle": "the control tick that recorded the row (0 for the first)"}


def topic_table(s: Session, topic: str) -> Table:
    """One topic (a name like ``/plant/state``, a Recorder key, or ``/events``)."""
    if topic == EVENTS_TOPIC:
        return _events_table(s)
    if topic == SESSION_TABLE:
        return session_table(s)
    td = s.topic(topic)
    cols = td.columns()
    units = _units(s, td.name, td)
    if _KEY_BY_TOPIC.get(td.name) in CYCLE_TOPICS:
        cols = {"cycle": td.seq.astype(np.int64), **cols}
    return Table(td.name, cols, units, _desc(td.name), _base_meta(s, td.name))


def _events_table(s: Session) -> Table:
    ev = s.events()
    if not ev:
        raise LogError(f"{s.path.name} has no events ({EVENTS_TOPIC} is empty)")
    cols: dict[str, np.ndarray] = {
        "t": np.array([e["t"] for e in ev], dtype=np.float64),
        "log_time": np.array([s.start_ns + round(e["t"] * 1e9) for e in ev], dtype=np.int64),
    }
    for k in ("level", "name", "message", "file"):
        cols[k] = np.array([str(e[k]) for e in ev], dtype=object)
    cols["line"] = np.array([int(e["line"]) for e in ev], dtype=np.int64)
    desc = {**_desc(EVENTS_TOPIC), "level": "debug, info, warning, error or fatal",
            "name": "who recorded it (e.g. safety.stale)",
            "file": "the source file that recorded it", "line": "its line"}
    return Table(EVENTS_TOPIC, cols, {"t": "s", "log_time": "ns since the Unix epoch"}, desc,
                 _base_meta(s, EVENTS_TOPIC))


def _asof(t_rows: np.ndarray, td: TopicData) -> np.ndarray:
    """Index into ``td`` of the last message with t ≤ each row's t (−1 before the first)."""
    return np.searchsorted(td.t, t_rows, side="right") - 1


def _take(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """a[idx] with idx −1 (no message) as NaN (floats) or 0 (integers, bools)."""
    ok = idx >= 0
    out = a[np.where(ok, idx, 0)] if len(a) else np.zeros(len(idx), dtype=a.dtype)
    if not ok.all():
        out = out.astype(np.float64) if out.dtype.kind == "f" else out.copy()
        out[~ok] = np.nan if out.dtype.kind == "f" else 0
    return out


def session_table(s: Session) -> Table:
    """The whole session, one row per control tick (see the module docstring)."""
    if not s.has("controller"):
        raise LogError(f"{s.path.name} has no /controller messages: no control ticks to "
                       "make a session table of")
    c = s.topic("controller")
    order = np.argsort(c.seq, kind="stable")
    n = len(order)
    t = np.asarray(c.t[order], dtype=np.float64)
    cycle = c.seq[order].astype(np.int64)
    cols: dict[str, np.ndarray] = {"cycle": cycle, "t": t,
                                   "log_time": np.asarray(c.log_time[order], dtype=np.int64)}
    units = {"t": "s", "log_time": "ns since the Unix epoch"}
    desc = {"cycle": "the control tick (0 for the first)",
            "t": "the tick's time on the session clock (/controller's t)",
            "log_time": "MCAP log time of the tick (session start + t)"}
    joins: dict[str, str] = {}
    for key in ("controller", "measurement", "estimate", "plant", *_ASOF):
        spec = TOPIC_BY_KEY.get(key)
        topic = spec.topic if spec is not None else "/rig/status"
        if not s.has(topic):
            continue
        td = s.topic(topic)
        if key == "controller":
            idx = order
            how = "the tick"
        elif key in CYCLE_TOPICS or (key == "plant" and len(td) == n
                                      and np.array_equal(td.t[np.argsort(td.seq)], t)):
            pos = np.full(n, -1, dtype=np.int64)
            by_seq = np.argsort(td.seq, kind="stable")  # row of the k-th recorded message
            m = min(n, len(by_seq))
            pos[:m] = by_seq[:m]
            idx = pos
            how = "cycle"
        else:
            idx = _asof(t, td)
            how = "as of the tick (last t <= the tick's t)"
        joins[topic] = how
        tunits = _units(s, topic, td)
        for name, a in td.columns().items():
            if name == "log_time" or (key == "controller" and name == "t"):
                continue
            col = f"{key}_{name}"
            cols[col] = _take(a, idx)
            if name in tunits:
                units[col] = tunits[name]
            desc[col] = f"{topic} {name} ({how})"
        if key == "controller":
            cols.pop("controller_t", None)
    meta = _base_meta(s, SESSION_TABLE)
    meta["pendhil.joins"] = json.dumps(joins)
    return Table(SESSION_TABLE, cols, units, desc, meta)


# ---------------------------------------------------------------------- writing
def write_table(table: Table, path: Path, fmt: str) -> None:
    """Write ``table`` as ``parquet`` (with field and schema metadata) or ``csv`` (with its
    ``NAME.csv-metadata.json`` sidecar)."""
    if fmt == "parquet":
        _write_parquet(table, path)
    elif fmt == "csv":
        _write_csv(table, path)
        csvw_path(path).write_text(json.dumps(_csvw(table, path), indent=1) + "\n",
                                   encoding="utf-8")
    else:
        raise LogError(f"a table exports as {' or '.join(TABLE_FORMATS)}, not {fmt!r}")


def csvw_path(path: Path) -> Path:
    """The CSV on the Web metadata file of ``path`` (``NAME.csv-metadata.json``)."""
    return path.with_name(path.name + "-metadata.json")


def _write_parquet(table: Table, path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    fields, arrays = [], []
    for name, a in table.columns.items():
        arr = pa.array(a.tolist() if a.dtype == object else a)
        meta = {"description": table.descriptions.get(name, "")}
        if name in table.units:
            meta["unit"] = table.units[name]
        fields.append(pa.field(name, arr.type, metadata=meta))
        arrays.append(arr)
    schema = pa.schema(fields, metadata=table.meta)
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), path)


def _write_csv(table: Table, path: Path) -> None:
    names = list(table.columns)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        # repr of a Python float is the shortest text that reads back to the same double
        rows = zip(*(table.columns[n].tolist() for n in names), strict=True)
        for row in rows:
            w.writerow([int(v) if isinstance(v, bool) else v for v in row])


def _datatype(a: np.ndarray) -> dict[str, str] | str:
    kind = a.dtype.kind
    if kind == "b":
        return {"base": "boolean", "format": "1|0"}
    if kind in "iu":
        return "integer"
    if kind == "f":
        return "double"
    return "string"


def _csvw(table: Table, path: Path) -> dict[str, Any]:
    columns = []
    for name, a in table.columns.items():
        col: dict[str, Any] = {"name": name, "titles": name, "datatype": _datatype(a),
                               "dc:description": table.descriptions.get(name, "")}
        if name in table.units:
            col["schema:unitText"] = table.units[name]
        columns.append(col)
    return {"@context": "http://www.w3.org/ns/csvw", "url": path.name,
            "dc:title": f"{table.meta['pendhil.source']} {table.name}",
            "tableSchema": {"columns": columns},
            "notes": [{k.removeprefix("pendhil."): (json.loads(v) if k in (
                "pendhil.metadata", "pendhil.joins") else v) for k, v in table.meta.items()}]}
