"""How a native run hands its ticks to the session's recorder.

The C loop writes every step into the chunk's arrays; :class:`TickHandover` gives the
recorder the rows stepped since it last did — in bulk (``Recorder.tick_rows``, the same
messages byte for byte) where the recorder takes them so, else one tick at a time
through the loop's tick emitter. Where the recorder says where its open chunk ends
(``Recorder.next_chunk_t``: the inline writer of a co-simulation), the loop also pauses
at the tick that closes it and the rows go over then, one piece a chunk (the default run:
34 hand-overs of 250 ticks instead of 113 pieces of ≤ 100; ``tests/cosim/
test_native_loop.py`` compares the sessions with the Python loop's); without it, at every
pause. Before any other record (an event, a disturbance), at the end and on an interrupt
the rows stepped so far go over first, so a session holds everything computed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..loop import LOOP_TICK_TOPICS, Measurement, tick_emitter


def chunk_cut_row(end: float | None, base: int, first: int, ts: float) -> int | None:
    """The row (``first`` or later) of the first tick at or past session time ``end``,
    the tick times computed as :meth:`TickHandover.rows` computes them — (base + row)·ts —
    so that the writer's cut falls on that very tick; None without an ``end``."""
    if end is None or not math.isfinite(end):
        return None
    k = max(first, int(end / ts) - base - 1)
    while (base + k) * ts < end:
        k += 1
    return k


class TickHandover:
    """The ticks of one native run on their way to its recorder (see the module doc)."""

    def __init__(self, rec: Any, ts: float) -> None:
        self.ts = ts
        self._emit = tick_emitter(rec)
        bulk = getattr(rec, "tick_rows", None)
        self._bulk: Callable[..., None] | None = bulk if callable(bulk) else None
        self._next_chunk_t: Callable[[], float | None] | None = getattr(
            rec, "next_chunk_t", None)
        self._m = Measurement(0.0, 0.0, 0.0, 0.0)
        self.c: dict[str, np.ndarray] = {}
        self.base = 0
        self.emitted = 0  # rows of the chunk handed over
        self._cut: int | None = None

    def start(self, c: dict[str, np.ndarray], base: int) -> None:
        """A new chunk of arrays, its first row step ``base``."""
        self.c, self.base, self.emitted = c, base, 0

    def cap(self, cap: int) -> int:
        """The row to pause at: ``cap``, or the tick after the one that closes the
        recorder's open chunk if that comes first."""
        self._cut = None
        if self._next_chunk_t is not None:
            self._cut = chunk_cut_row(self._next_chunk_t(), self.base, self.emitted, self.ts)
        return cap if self._cut is None else min(cap, self._cut + 1)

    def paused(self, row: int, pause: bool) -> None:
        """The loop stopped after ``row`` rows; ``pause``: only to report progress (not
        an event, not the chunk's end): the rows wait for the chunk's closing tick."""
        if pause and self._cut is not None and row <= self._cut:
            return
        self.rows(row)

    def rows(self, b: int) -> None:
        """Hand rows ``emitted`` … ``b``−1 of the chunk over."""
        a, c, ts, base = self.emitted, self.c, self.ts, self.base
        if b <= a:
            return
        self.emitted = b
        if self._bulk is not None:
            t = (base + np.arange(a, b, dtype=np.int64)) * ts  # = (base + a + i) * ts
            tm = c["tm"][a:b]
            parts = {"plant": (c["outputs"][a:b],),
                     # its own sample time; NaN (nothing arrived yet) is the tick's
                     "measurement": (np.where(tm == tm, tm, t), c["meas"][a:b],
                                     c["valid"][a:b]),
                     "controller": (c["u_req"][a:b], c["u_applied"][a:b], c["w"][a:b],
                                    c["flags"][a:b])}
            if "xraw" in c:
                parts["estimate"] = (c["xraw"][a:b],)
            self._bulk(tuple(k for k in LOOP_TICK_TOPICS if k in parts), t, parts)
            return
        m, emit = self._m, self._emit
        outs = c["outputs"][a:b].tolist()
        tm, meas, valid = c["tm"][a:b].tolist(), c["meas"][a:b].tolist(), c["valid"][a:b]
        ureq, uap, w = c["u_req"][a:b].tolist(), c["u_applied"][a:b].tolist(), c["w"][a:b]
        flags = c["flags"][a:b].tolist()
        xraw = c["xraw"][a:b].tolist() if "xraw" in c else None
        wl, vl = w.tolist(), valid.tolist()
        for i in range(b - a):
            m.t = tm[i]
            m.x, m.theta, m.F = meas[i]
            m.valid = bool(vl[i])
            emit((base + a + i) * ts, tuple(outs[i]), m,
                 None if xraw is None else xraw[i], ureq[i], uap[i], wl[i], flags[i])
