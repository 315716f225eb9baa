"""What a session's data means: :mod:`.summary` (the metrics of ``pendhil analyze``) and
:mod:`.rigstatus` (the rig's RigStatus frames decoded into ``/rig/status``).

:data:`DECODERS` is how the writer derives a topic (``TopicSpec.derived_from`` in
:data:`pendhil.log.topics.TOPICS`): one decoder class per derived topic's key, fed the
payloads of its source topic as they are written.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from .rigstatus import RigStatusDecoder


class TopicDecoder(Protocol):
    """Derives one topic's MCAP message records from its source topic's payloads."""

    def records(self, payload: np.ndarray, log_times: Callable[[np.ndarray], np.ndarray],
                channel: int) -> tuple[np.ndarray, bytes, int] | None:
        """(log times, message records, size of one record) for the source payloads
        ``payload`` ((n, 4 + size) uint8, CDR header included) on ``channel``, or None."""
        ...


#: derived topic key → its decoder (built once per session that has the topic)
DECODERS: dict[str, Callable[[], TopicDecoder]] = {"rig_status": RigStatusDecoder}
