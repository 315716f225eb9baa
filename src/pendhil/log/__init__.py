"""Session logs: the MCAP recorder, the reader, crash recovery and the metrics.

``from pendhil.log import Recorder, open_session`` (interfaces.md §3);
``from pendhil.log.metrics import response_metrics``.
"""

from .errors import CorruptLogError, LogError, MissingTopicError, NotMcapError
from .reader import Session, TopicData, open_session
from .recorder import Recorder, RecorderError
from .recovery import recover

__all__ = ["CorruptLogError", "LogError", "MissingTopicError", "NotMcapError", "Recorder",
           "RecorderError", "Session", "TopicData", "open_session", "recover"]
