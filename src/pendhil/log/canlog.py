"""A live CAN log beside the session: the recorded frames in a CAN tool's format.

With ``Recorder.create(..., can_log=PATH)`` the MCAP writer (in its own process, off the
control loop) also hands every ``/can/frames`` message to python-can's writer for PATH's
suffix (``can.Logger``: ``.log`` candump, ``.asc``, ``.blf``, ``.csv``, ``.trc`` …),
as the writer receives them: timestamp = the frame's log time (Unix s), ``is_rx`` = received
by the controller, channel 0. The file is flushed with each batch and closed at the end
(a killed session leaves what was flushed; ``pendhil log export`` rebuilds it from the
MCAP). A CAN log that cannot be written (full disk) is closed where it stands and named in
the session's report (:class:`SessionWriteError` at close), the MCAP session is finished.
"""

from __future__ import annotations

from typing import Any

import can
import numpy as np

from .errors import SessionWriteError
from .naming import os_error_text
from .schemas import TOPIC_BY_KEY

_CAN = TOPIC_BY_KEY["can"].dtype


def writable_suffixes() -> list[str]:
    """The CAN log suffixes python-can can write here (``.mf4`` only with asammdf)."""
    try:
        from can.io.logger import MESSAGE_WRITERS
    except ImportError:  # pragma: no cover - python-can moved it
        return [".asc", ".blf", ".csv", ".log", ".trc"]
    out = sorted(MESSAGE_WRITERS)
    if ".mf4" in out:
        try:
            import asammdf  # noqa: F401
        except ImportError:
            out.remove(".mf4")
    return out


class CanLogFile:
    """python-can's writer for ``path``, fed with ``/can/frames`` CDR payloads.

    A write failure (disk full, I/O error) does not raise: the CAN log is closed where it
    is, :attr:`error` names the file and the errno (the session's report carries it, so
    the command ends with one ``pendhil: error:`` line), and the MCAP session goes on.
    """

    def __init__(self, path: str, channel: int = 0) -> None:
        self.path = path
        self.channel = channel
        #: the first write failure ("" while none)
        self.error = ""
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
