"""Session logs: the MCAP recorder, the reader, crash recovery.

``from pendhil.log import Recorder, open_session``.

One session = one MCAP file in ``logs/`` (``YYYYmmdd-HHMMSS-<scenario>[-n].mcap``, written
as ``.mcap.part`` and renamed at the end). Topics (all cdr/ros2msg, fixed size, every
message with its sample time ``t`` and log_time = session start + t):

==================  ================================  =====================================
topic               schema                            fields
==================  ================================  =====================================
/plant/state        pendhil_msgs/msg/PlantState       t x x_dot theta theta_dot force
                                                      force_dot p_a p_b friction
/measurement        pendhil_msgs/msg/Measurement      t x theta force valid
/estimate           pendhil_msgs/msg/StateEstimate    t x x_dot theta theta_dot force
                                                      force_dot (x̂, eq. 22 order)
/controller         pendhil_msgs/msg/ControllerOutput t u_req u_applied w flags
/disturbance        pendhil_msgs/msg/Disturbance      t f_dist tau_dist (stored as steps)
/can/frames         pendhil_msgs/msg/CanFrame         t can_id dlc rx cls data[8]
/loop/timing        pendhil_msgs/msg/LoopTiming       t lateness cycle latency overrun
/events             foxglove.Log (json)               timestamp level message name file line
==================  ================================  =====================================

The control loop records the fixed topics of one tick — plant state, measurement,
estimate, controller — in ONE call, ``Recorder.tick_writer(...)``: one ring slot, split by
the writer process into the same topics and messages the per-topic methods give
(``pendhil.loop.ControlLoop`` does this; the per-topic methods remain for everything else).

Metadata records: ``session`` (pendhil version, git revision, scenario, clock, start
time and whatever scalars the caller passed), one record per dict the caller passed
(``plant``, ``controller`` gains at full precision, ``hil`` bus profile …) and ``end``
(status, counts, messages per topic, records dropped). Attachments: the scenario file
(and whatever else the caller attaches).

Open a file in Foxglove (File → Open local file) to plot any field, or in Python::

    s = open_session("logs/<file>.mcap")      # also a .mcap.part left by a crash
    s.topic("plant")["theta"]                  # numpy, gathered without a Python loop
    s.topic("controller", t0=8.0, t1=10.0)     # a time window
    s.events(); s.metadata; s.attachments

``pendhil log list|info|recover`` and ``pendhil analyze`` work on these files (a damaged
file — a chunk CRC or the data section CRC that does not match — is reported as such and
``recover`` keeps its intact chunks). Only regular files are opened as sessions (a FIFO or
device named ``x.mcap`` is refused, never waited on); a ``.part`` being recorded is locked
by its writer and ``recover`` refuses it (:mod:`~pendhil.log.record.livelock`).

Packages, by job (each imports only the shared modules and the packages above it):

- :mod:`~pendhil.log.topics` — THE topic table: every topic of a session (the recorded
  ones and the derived ``/rig/status``), its schema, units, whether it rides in the
  per-tick ring record, whether it is stored as steps. :mod:`~pendhil.log.errors`,
  :mod:`~pendhil.log.naming` (file names) are shared too.
- :mod:`~pendhil.log.mcap` — the MCAP format: record building and the summary
  (``records``), the scanner, the reader (:func:`open_session`), crash recovery, ros2msg
  schema parsing.
- :mod:`~pendhil.log.record` — the recording transport: the :class:`Recorder` API, the
  shared-memory ring, the writer (process or thread) that drains it into MCAP, SIGTERM
  handling, the live lock, metadata and events.
- :mod:`~pendhil.log.export` — other tools' formats: CAN logs (live and exported),
  Parquet/CSV tables, a rosbag2 bag, the ``pendhil_msgs`` package, the Foxglove layout.
- :mod:`~pendhil.log.analysis` — what a session means: the metrics summary of
  ``pendhil analyze`` and the decoding of the rig's status frames (``/rig/status``).
"""

from typing import TYPE_CHECKING, Any

from .errors import (
    CorruptLogError,
    LogError,
    MissingTopicError,
    NotMcapError,
    RecorderError,
    SessionTerminated,
    SessionWriteError,
)
from .record.config import Clock, OnFull, WriterKind
from .record.recorder import Recorder

if TYPE_CHECKING:
    from .mcap.reader import Session, TopicData, open_session
    from .mcap.recovery import NothingRecoveredError, recover

#: the reading side, imported on first use: a co-simulation that records never reads, and
#: the reader and the recovery took half of the recorder's import time (~15 ms)
_LAZY = {"Session": "reader", "TopicData": "reader", "open_session": "reader",
         "NothingRecoveredError": "recovery", "recover": "recovery"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".mcap.{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["Clock", "CorruptLogError", "LogError", "MissingTopicError", "NotMcapError",
           "NothingRecoveredError", "OnFull", "Recorder", "RecorderError", "Session",
           "SessionTerminated", "SessionWriteError", "TopicData", "WriterKind",
           "open_session", "recover"]
