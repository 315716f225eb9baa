"""Session logs: the MCAP recorder, the reader, crash recovery and the metrics.

``from pendhil.log import Recorder, open_session`` (interfaces.md §3);
``from pendhil.log.metrics import response_metrics``.
"""

from .recorder import Recorder, RecorderError

__all__ = ["Recorder", "RecorderError"]
