"""Ring slots → CDR message payloads per topic, with numpy (no loop over messages).

A drained batch of fixed records (topic records and tick records, see
:mod:`pendhil.log.record.ring`) becomes, per topic present, one ``(n, 4 + size)`` byte matrix of
CDR payloads in ticket order: a topic record's body as it is, a tick record's region of
that topic with the tick's ``t`` in front (or the region's own ``t`` for the topics of
``TICK_OWN_TIME``) — byte for byte what the topic record of the same values gives.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..topics import CDR_HEADER, RECORDED
from .ring import KIND_TICK, TICK_OFFSETS, TICK_OWN_TIME

_CDR = np.frombuffer(CDR_HEADER, dtype=np.uint8)
_SIZES = [spec.size for spec in RECORDED]
_TICK_OFFSETS = [TICK_OFFSETS.get(spec.key, 0) for spec in RECORDED]
_OWN_TIME = [spec.key in TICK_OWN_TIME for spec in RECORDED]


def topic_payloads(kinds: np.ndarray, rows: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
    """``(topic index, payloads)`` for each topic in the records ``rows`` (ring slots, in
    ticket order) of kinds ``kinds`` (topic index + 1, or ``KIND_TICK``); ``payloads`` is
    ``(n, 4 + size)`` uint8: the CDR header and the message body, in ticket order."""
    tick = kinds == KIND_TICK
    masks = rows[:, 4:8].copy().view("<u4").reshape(len(kinds)) if tick.any() else None
    # the kinds present (small non-negative ints): a bincount, not np.unique, which
    # imports numpy.ma (≈ 7 ms of a recorded co-simulation's start)
    present = {int(k) - 1 for k in np.flatnonzero(np.bincount(kinds[~tick].astype(np.intp)))}
    if masks is not None:
        bits = int(np.bitwise_or.reduce(masks[tick]))
        present |= {k for k in range(len(RECORDED)) if bits >> k & 1}
    for k in sorted(present):
        size = _SIZES[k]
        if masks is None:
            from_tick = None
            sel = rows if len(present) == 1 else rows[kinds == k + 1]
        else:
            in_tick = tick & ((masks >> k) & 1).astype(bool)
            chosen = (kinds == k + 1) | in_tick
            sel = rows[chosen]
            from_tick = in_tick[chosen]
        payload = np.empty((len(sel), 4 + size), dtype=np.uint8)
        payload[:, :4] = _CDR
        if from_tick is None or not from_tick.any():
            payload[:, 4:] = sel[:, 8:8 + size]
        else:
            body = _tick_bodies(sel[from_tick], k)
            if from_tick.all():
                payload[:, 4:] = body
            else:
                payload[~from_tick, 4:] = sel[~from_tick, 8:8 + size]
                payload[from_tick, 4:] = body
        yield k, payload


def _tick_bodies(tr: np.ndarray, k: int) -> np.ndarray:
    """The CDR bodies of topic ``k`` in the tick records ``tr``."""
    size, off = _SIZES[k], _TICK_OFFSETS[k]
    if _OWN_TIME[k]:  # the topic's region holds its own t
        return tr[:, off:off + size]
    body = np.empty((len(tr), size), dtype=np.uint8)
    body[:, :8] = tr[:, 8:16]
    body[:, 8:] = tr[:, off:off + size - 8]
    return body
