"""The writer's loop: drain the ring into the session file, flush on schedule."""

from __future__ import annotations

import math
import time
from typing import Any

from .consumer import Consumer
from .writer import SessionWriter

#: poll interval (s) while a virtual-time producer waits for the writer now and then …
FAST_POLL_S = 0.001
#: … for this long (s) after it last waited
FAST_POLL_HOLD_S = 1.0


def run_consumer(writer: SessionWriter, consumer: Consumer, flush_interval: float,
                 alive: Any = None, poll: float = 0.01) -> tuple[str, dict[str, Any], int]:
    """Drain until a close record arrives (or ``alive()`` turns False); flush on schedule.

    After every drain the producers learn what is on disk (:meth:`Consumer.publish`); a
    producer waiting for that (virtual time, see :meth:`pendhil.log.record.ring.Producer.room`)
    gets the open chunk flushed at once, and for ``FAST_POLL_HOLD_S`` after a wait the
    loop polls every ``FAST_POLL_S`` instead of every ``poll`` (a co-simulation produces
    the 0.5 s of session it may run ahead in ~10 ms: a 10 ms poll would halve its speed).
    Returns (status, counts, dropped) from the close record, or ``("aborted", {...}, 0)``
    when the recording side vanished.
    """
    last_flush = time.monotonic()
    last_wait = -math.inf  # when a producer was last seen waiting
    batch = 8192  # Consumer.drain's default limit: a full batch means a backlog
    while True:
        n = consumer.drain(batch)
        if writer.close_request is not None:
            req = writer.close_request
            return req.get("status", "ok"), req.get("counts", {}), int(req.get("dropped", 0))
        now = time.monotonic()
        waiting = consumer.producer_waiting
        if waiting:
            last_wait = now
        if now - last_flush >= flush_interval or (waiting and n < batch and writer.pending):
            writer.flush()
            last_flush = now
        consumer.publish(writer.persisted_t, not writer.pending)
        if writer.error is not None:
            consumer.fail(writer.error.errno or 1)
        if alive is not None and not alive():
            consumer.drain(limit=consumer.nslots)  # what is there now, once (bounded)
            if writer.close_request is not None:  # it did close, just before going
                continue
            return "aborted", {"reason": "the recording process ended without close()"}, 0
        # sleep unless a backlog is waiting: with the loop recording every ms, a drain
        # nearly always finds a few new slots, and sleeping only on an empty ring kept this
        # process draining back to back (a third of a CPU in HIL) — its memory and system
        # traffic made the real-time rig thread of the recording process wake up to 14 ms
        # late (stale-sensor trips); one pass per ``poll`` takes the same data in batches.
        # A producer that waits (virtual time only: never the real-time loop) is served at
        # once, and polled for fast while it keeps coming back.
        if n < batch:
            time.sleep(FAST_POLL_S if now - last_wait < FAST_POLL_HOLD_S else poll)
