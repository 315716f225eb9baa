"""``/rig/status``: the rig's RigStatus frames decoded beside the raw ``/can/frames``.

The writer derives this topic itself from the CAN frames it records (no hook in the
control loop): every *received* RigStatus frame whose data the controller used (E2E class
OK or WRONG_SEQUENCE, :data:`pendhil.can.e2e.ACCEPTED`) becomes one message, decoded with
the session's DBC (:func:`pendhil.can.contract.load_contract`, so ``PENDHIL_DBC`` applies),
at the frame's arrival time ``t``. A session without such frames (a co-simulation) has
the channel and no messages.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..mcap.records import MESSAGE_HEAD, message_records
from ..topics import TOPIC_BY_KEY

#: (our field, the DBC's RigStatus signal) for the decoded signals
SIGNALS: tuple[tuple[str, str], ...] = (
    ("valve_applied", "ValveApplied"), ("uptime", "Uptime"), ("cmd_errors", "CmdErrors"),
    ("state", "State"), ("end_stop_neg", "EndStopNeg"), ("end_stop_pos", "EndStopPos"),
    ("over_pressure", "OverPressure"), ("cmd_timeout", "CmdTimeout"),
    ("cmd_e2e_error", "CmdE2EError"), ("sensor_fault", "SensorFault"),
)
#: the topic (its entry in :data:`pendhil.log.topics.TOPICS`: derived from ``can`` in the
#: sessions with a ``hil`` metadata record)
RIG_STATUS = TOPIC_BY_KEY["rig_status"]
_CAN = TOPIC_BY_KEY["can"].dtype


class RigStatusDecoder:
    """Turns the CDR payloads of ``/can/frames`` into ``/rig/status`` payloads (a
    :class:`pendhil.log.analysis.TopicDecoder`)."""

    def __init__(self) -> None:
        from ...can.contract import load_contract
        from ...can.e2e import ACCEPTED

        codec = load_contract().status
        self._codec: Any = codec
        self.frame_id = int(codec.frame_id)
        self._accepted = np.array(sorted(int(c) for c in ACCEPTED), dtype=np.uint8)
        self._ix = [codec.index[sig] for _f, sig in SIGNALS]
        self._dtype = RIG_STATUS.dtype

    def payloads(self, can_payload: np.ndarray) -> np.ndarray | None:
        """``(n, 4 + size)`` uint8 CDR payloads of the status frames among the ``/can/frames``
        payloads ``can_payload`` (CDR header included), or None when there are none."""
        body = np.ascontiguousarray(can_payload[:, 4:]).view(_CAN).reshape(len(can_payload))
        sel = np.flatnonzero((body["can_id"] == self.frame_id) & body["rx"]
                             & (body["dlc"] == 8) & np.isin(body["cls"], self._accepted))
        if len(sel) == 0:
            return None
        out = np.zeros(len(sel), dtype=self._dtype)
        for j, k in enumerate(sel):
            row = body[k]
            values = self._codec.decode(bytes(row["data"]))
            rec = out[j]
            rec["t"] = row["t"]
            rec["counter"] = int(row["data"][1]) & 0x0F
            rec["cls"] = row["cls"]
            for (name, _sig), i in zip(SIGNALS, self._ix, strict=True):
                rec[name] = values[i]
        payload = np.empty((len(sel), 4 + self._dtype.itemsize), dtype=np.uint8)
        payload[:, :4] = can_payload[0, :4]
        payload[:, 4:] = out.view(np.uint8).reshape(len(sel), -1)
        return payload

    def records(self, can_payload: np.ndarray, log_times: Callable[[np.ndarray], np.ndarray],
                channel: int) -> tuple[np.ndarray, bytes, int] | None:
        """The MCAP message records on ``channel`` for the status frames among
        ``can_payload``: (log times, records, size of one record), or None."""
        payload = self.payloads(can_payload)
        if payload is None:
            return None
        lt = log_times(payload[:, 4:12].copy().view("<f8").reshape(len(payload)))
        return lt, message_records(channel, lt, payload), MESSAGE_HEAD + payload.shape[1]
