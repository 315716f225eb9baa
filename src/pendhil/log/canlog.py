"""A live CAN log beside the session: the recorded frames in a CAN tool's format.

With ``Recorder.create(..., can_log=PATH)`` the MCAP writer (in its own process, off the
control loop) also hands every ``/can/frames`` message to python-can's writer for PATH's
suffix (``can.Logger``: ``.log`` candump, ``.asc``, ``.blf``, ``.csv``, ``.trc`` …),
as the writer receives them: timestamp = the frame's log time (Unix s), ``is_rx`` = received
by the controller, channel 0. The file is flushed with each batch and closed at the end
(a killed session leaves what was flushed; ``pendhil log export`` rebuilds it from the
MCAP).
"""

from __future__ import annotations

from typing import Any

import can
import numpy as np

from .errors import SessionWriteError
from .schemas import TOPIC_BY_KEY

_CAN = TOPIC_BY_KEY["can"].dtype


class CanLogFile:
    """python-can's writer for ``path``, fed with ``/can/frames`` CDR payloads."""

    def __init__(self, path: str, channel: int = 0) -> None:
        self.path = path
        self.channel = channel
        try:
            self._writer: Any = can.Logger(path)
        except (OSError, ValueError) as exc:
            raise SessionWriteError(f"cannot write the CAN log {path}: {exc}") from None

    def write(self, payload: np.ndarray, log_time: np.ndarray) -> None:
        """The frames of ``payload`` (``(n, 4 + size)`` CDR rows) at ``log_time`` (ns)."""
        body = np.ascontiguousarray(payload[:, 4:]).view(_CAN).reshape(len(payload))
        on_msg = self._writer.on_message_received
        for row, lt in zip(body.tolist(), (log_time / 1e9).tolist(), strict=True):
            _t, cid, dlc, rx, _cls, data = row
            on_msg(can.Message(timestamp=lt, arbitration_id=cid, is_extended_id=cid > 0x7FF,
                               dlc=dlc, data=bytes(data[:dlc]), is_rx=bool(rx),
                               channel=self.channel))
        flush = getattr(getattr(self._writer, "file", None), "flush", None)
        if flush is not None:
            flush()

    def close(self) -> None:
        self._writer.stop()
