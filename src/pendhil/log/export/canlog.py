"""A live CAN log beside the session: the recorded frames in a CAN tool's format.

With ``Recorder.create(..., can_log=PATH)`` the MCAP writer (in its own process, off the
control loop) also hands every ``/can/frames`` message to python-can's writer for PATH's
suffix (``can.Logger``; the suffixes of :func:`writable_suffixes`, those that read back
frame for frame), as the writer receives them: timestamp = the frame's log time (Unix s),
``is_rx`` = received by the controller, channel = :func:`bus_channel` (candump writes the
name, ASC/BLF/TRC its number), an ASC file's ``date`` header the session start. The file
is flushed with each batch and closed at the end (a killed session leaves what was
flushed; ``pendhil log export`` rebuilds it from the MCAP). A CAN log that cannot be
written (full disk) is closed where it stands and named in the session's report
(:class:`SessionWriteError` at close), the MCAP session is finished.
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

import can
import numpy as np
from can.util import channel2int

from ..errors import SessionWriteError
from ..naming import os_error_text
from ..topics import TOPIC_BY_KEY

_CAN = TOPIC_BY_KEY["can"].dtype


def have_asammdf() -> bool:
    try:
        import asammdf  # noqa: F401
    except ImportError:
        return False
    return True


def writable_suffixes() -> list[str]:
    """The CAN log suffixes written here: python-can's formats that its own readers read
    back frame for frame (timestamp, ID, data; direction where the format has one) —
    ``.asc``, ``.blf``, ``.csv``, ``.log`` (candump), ``.trc`` (PEAK), ``.mf4`` (ASAM MDF,
    only with asammdf installed); ``tests/log/test_log_export.py`` checks each. Not
    python-can's ``.db`` (its SQLite writer drops frames still queued when it stops: 1503
    of 1550 kept), ``.txt`` (a printout, no reader) or ``.gz`` variants (untested here)."""
    out = [".asc", ".blf", ".csv", ".log", ".trc"]
    if have_asammdf():
        out.append(".mf4")
    return sorted(out)


def check_suffix(path: str) -> None:
    """Raise :class:`SessionWriteError` unless ``path``'s suffix is one written here."""
    suffix = Path(path).suffix.lower()
    if suffix in writable_suffixes():
        return
    formats = ", ".join(writable_suffixes())
    if suffix == ".mf4":
        raise SessionWriteError(
            f"cannot write the CAN log {path}: its format needs a package that is not "
            f"installed (asammdf: pip install asammdf); formats written here: {formats}")
    raise SessionWriteError(
        f"cannot write the CAN log {path}: {suffix or 'no suffix'} is not a format that "
        f"reads back frame for frame; formats written here: {formats}")


def bus_channel(metadata: Mapping[str, Mapping[str, str]]) -> int | str:
    """The channel a session's frames carry in a CAN log: its bus channel (the ``hil``
    record's ``channel``) when that names a numbered interface (``vcan0``, ``can1``,
    ``PCAN_USBBUS1``: python-can's ``channel2int`` finds a number), else 0 (the virtual
    bus's ``pendhil``, a co-simulation): candump then writes ``can0``."""
    channel = metadata.get("hil", {}).get("channel", "")
    return channel if channel and channel2int(channel) is not None else 0


def asc_datetime(dt: datetime) -> str:
    """An ASC header time, ``Thu Dec 24 01:56:49.005 2026``: milliseconds always three
    digits (python-can writes them unpadded, so 5 ms reads back as .5 s)."""
    return f"{dt.strftime('%a %b %d %H:%M:%S')}.{dt.microsecond // 1000:03d} {dt.year}"


#: the header python-can's ASCWriter writes when it opens a file (after its date line)
_ASC_HEADER_REST = "base hex  timestamps absolute\ninternal events logged\n"


def set_asc_date(writer: Any, start_ns: int) -> None:
    """Make a just-opened :class:`can.io.ASCWriter`'s ``date`` header the session start
    (python-can writes the time the file was opened) and its ``Begin Triggerblock`` time
    three-digit milliseconds (:func:`asc_datetime`). The header is rewritten whole; a
    stream that cannot seek, or one that holds more than the header, keeps python-can's."""
    if not isinstance(writer, can.io.ASCWriter):
        return
    # the Triggerblock line too (python-can formats it with the same method)
    writer._format_header_datetime = asc_datetime  # type: ignore[method-assign]
    fh = writer.file
    head = f"date {asc_datetime(datetime.fromtimestamp(start_ns / 1e9))}\n{_ASC_HEADER_REST}"
    try:
        fh.flush()
        written = fh.tell()
        if not fh.seekable() or written == 0 or written > len(head) + 8:
            return  # not python-can's fresh header (its date differs by ≤ 2 characters)
        fh.seek(0)
        fh.truncate()
        fh.write(head)
    except (OSError, ValueError):
        return


class CanLogFile:
    """python-can's writer for ``path``, fed with ``/can/frames`` CDR payloads.

    A write failure (disk full, I/O error) does not raise: the CAN log is closed where it
    is, :attr:`error` names the file and the errno (the session's report carries it, so
    the command ends with one ``pendhil: error:`` line), and the MCAP session goes on.
    """

    def __init__(self, path: str, channel: int | str = 0, start_ns: int | None = None) -> None:
        self.path = path
        self.channel = channel
        #: the first write failure ("" while none)
        self.error = ""
        check_suffix(path)
        try:
            self._writer: Any = can.Logger(path)
        except (NotImplementedError, ImportError) as exc:
            raise SessionWriteError(
                f"cannot write the CAN log {path}: its format needs a package that is not "
                f"installed ({exc}); formats written here: "
                f"{', '.join(writable_suffixes())} (optionally .gz-compressed)") from None
        except ValueError as exc:
            raise SessionWriteError(
                f"cannot write the CAN log {path}: {exc}; formats written here: "
                f"{', '.join(writable_suffixes())} (optionally .gz-compressed)") from None
        except OSError as exc:
            raise SessionWriteError(f"cannot write the CAN log {path}: "
                                    f"{os_error_text(exc)}") from None
        if start_ns is not None:
            set_asc_date(self._writer, start_ns)

    def write(self, payload: np.ndarray, log_time: np.ndarray) -> None:
        """The frames of ``payload`` (``(n, 4 + size)`` CDR rows) at ``log_time`` (ns)."""
        if self.error:
            return
        body = np.ascontiguousarray(payload[:, 4:]).view(_CAN).reshape(len(payload))
        on_msg = self._writer.on_message_received
        try:
            for row, lt in zip(body.tolist(), (log_time / 1e9).tolist(), strict=True):
                _t, cid, dlc, rx, _cls, data = row
                on_msg(can.Message(timestamp=lt, arbitration_id=cid,
                                   is_extended_id=cid > 0x7FF, dlc=dlc,
                                   data=bytes(data[:dlc]), is_rx=bool(rx),
                                   channel=self.channel))
            flush = getattr(getattr(self._writer, "file", None), "flush", None)
            if flush is not None:
                flush()
        except OSError as exc:
            self._failed(exc)

    def _failed(self, exc: OSError) -> None:
        self.error = f"cannot write the CAN log {self.path}: {os_error_text(exc)}"
        try:
            self._writer.stop()
        except (OSError, ValueError):
            pass  # what reached the file stays; the rest had no room

    def close(self) -> None:
        """Flush and close (a failure is kept in :attr:`error`, not raised)."""
        if self.error:
            return
        try:
            self._writer.stop()
        except OSError as exc:
            self._failed(exc)
