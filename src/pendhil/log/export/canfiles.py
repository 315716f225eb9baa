"""A session's data in other tools' formats: the bus for CAN tools, topics as tables.

``export_can(session, path, fmt)`` writes the recorded ``/can/frames`` through python-can's
own writers (``can.io``): ``candump`` (SocketCAN's ``candump -l`` text, ``.log``), ``asc``
(Vector ASCII), ``blf`` (Vector binary logging format) and ``csv`` (python-can's CSV), so
``python -m can.logconvert``, ``python -m can.player``, ``cantools decode``, SavvyCAN and
Vector tools read them. What each format keeps:

==========  =========================  =========  ==========  ==================
format      timestamp                  direction  channel     reader
==========  =========================  =========  ==========  ==================
candump     Unix s, µs (absolute)      R / T      ``canN``    ``can.LogReader``
asc         s since the first frame,   Rx / Tx    N (1-based  ``can.LogReader``
            µs; the date in a header              in file)
blf         Unix s, ns                 flag       N           ``can.LogReader``
csv         Unix s, full float         –          –           ``can.LogReader``
==========  =========================  =========  ==========  ==================

A frame's timestamp is its MCAP log time (session start + ``t``, Unix seconds); ``rx``
true (received by the controller) is ``is_rx``. The E2E class (``cls``) has no place in
these formats and is not written.

``export_table(session, topic, path, fmt)`` writes one numeric topic as ``parquet``
(pyarrow) or ``csv``: one column per field, named by the field (a fixed array
``data[8]`` becomes ``data_0`` … ``data_7``), ``t`` the sample time in seconds on the
session clock, ``log_time`` the MCAP log time (Unix ns).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import numpy as np

from ..errors import LogError
from ..mcap.reader import Session, TopicData
from ..naming import os_error_text
from ..topics import TOPIC_BY_KEY
from .canlog import bus_channel, have_asammdf, set_asc_date

#: format → (python-can writer class, file suffix)
CAN_FORMATS: dict[str, tuple[type[Any], str]] = {
    "candump": (can.io.CanutilsLogWriter, ".log"),
    "asc": (can.io.ASCWriter, ".asc"),
    "blf": (can.io.BLFWriter, ".blf"),
    "csv": (can.io.CSVWriter, ".csv"),
    "trc": (can.io.TRCWriter, ".trc"),
    "mf4": (can.io.MF4Writer, ".mf4"),  # needs asammdf (named when it is missing)
}
TABLE_FORMATS = ("parquet", "csv")
CAN_TOPIC = TOPIC_BY_KEY["can"].topic


def can_messages(s: Session, channel: int | str = 0) -> Iterator[can.Message]:
    """The session's ``/can/frames`` as python-can messages, in log-time order:
    timestamp = log time (Unix s), 11-bit or 29-bit ID by value, data cut to the DLC,
    ``is_rx`` = the recorded direction, ``channel`` as given."""
    f = s.topic("can")
    ts = f.log_time / 1e9
    ids, dlcs, rxs, data = f["can_id"], f["dlc"], f["rx"], f["data"]
    for i in range(len(f)):
        n = int(dlcs[i])
        cid = int(ids[i])
        yield can.Message(timestamp=float(ts[i]), arbitration_id=cid,
                          is_extended_id=cid > 0x7FF, dlc=n, data=bytes(data[i][:n]),
                          is_rx=bool(rxs[i]), channel=channel)


def default_path(s: Session, fmt: str, topic: str | None = None) -> Path:
    """Where an export goes without ``--out``: beside the session, named after it."""
    stem = s.path.name.removesuffix(".part").removesuffix(".mcap")
    if topic is None:
        return s.path.with_name(stem + CAN_FORMATS[fmt][1])
    slug = topic.strip("/").replace("/", "_")
    return s.path.with_name(f"{stem}.{slug}.{fmt}")


def export_can(s: Session, path: str | Path, fmt: str,
               channel: int | str | None = None) -> int:
    """Write the session's CAN frames to ``path`` in ``fmt`` (a key of ``CAN_FORMATS``)
    with python-can's writer for it; returns the number of frames written. ``channel``
    (default: the session's bus channel) goes into every frame; an ASC file's ``date``
    header is the session start."""
    if channel is None:
        channel = bus_channel(s.metadata)
    if fmt == "mf4" and not have_asammdf():
        raise LogError(f"cannot write {path}: the mf4 format (ASAM MDF) needs asammdf, "
                       "which is not installed (pip install asammdf)")
    if fmt not in CAN_FORMATS:
        raise LogError(f"unknown CAN log format {fmt!r} (one of {', '.join(CAN_FORMATS)})")
    if not s.has("can"):
        raise LogError(f"{s.path.name} has no CAN frames ({CAN_TOPIC} is empty: a "
                       "co-simulation session has no bus)")
    cls = CAN_FORMATS[fmt][0]
    n = 0
    with written(path):
        writer = cls(str(path))
        set_asc_date(writer, s.start_ns)
        try:
            for msg in can_messages(s, channel):
                writer.on_message_received(msg)
                n += 1
        finally:
            try:
                writer.stop()
            except OSError:
                pass  # the write that failed is the error reported
    return n


@contextlib.contextmanager
def written(path: str | Path) -> Iterator[None]:
    """Around writing the new file ``path``: an ``OSError`` (full disk, read-only, I/O)
    removes what was half written and becomes one :class:`LogError` naming the file and
    the errno (the session it came from is untouched)."""
    try:
        yield
    except OSError as exc:
        try:
            Path(path).unlink()
        except OSError:
            pass
        raise LogError(f"cannot write {path}: {os_error_text(exc)}; nothing written "
                       "(the session is untouched)") from None


def numeric_topics(s: Session) -> list[str]:
    """Names of the session's topics with messages and a fixed-size numeric schema."""
    return [n for n, i in s.topics.items() if i.fixed_size and i.count > 0]


def table_columns(td: TopicData) -> dict[str, np.ndarray]:
    """Column name → 1-D array (:meth:`TopicData.columns`)."""
    return td.columns()


def export_table(s: Session, topic: str, path: str | Path, fmt: str) -> int:
    """Write one topic, ``/events`` or the whole-session table (``session``) as a table
    (``parquet`` or ``csv``) with its units and the session's metadata
    (:mod:`pendhil.log.export.tables`); returns the rows."""
    from .tables import csvw_path, topic_table, write_table

    if fmt not in TABLE_FORMATS:
        raise LogError(f"a topic exports as {' or '.join(TABLE_FORMATS)}, not {fmt!r}")
    table = topic_table(s, topic)
    p = Path(path)
    try:
        with written(path):
            write_table(table, p, fmt)
    except LogError:
        if fmt == "csv":  # the sidecar goes with its table
            with contextlib.suppress(OSError):
                csvw_path(p).unlink()
        raise
    return len(table)
