"""Ring slots → CDR message payloads per topic, with numpy (no loop over messages).

A drained batch of fixed records (topic records and tick records, see
:mod:`pendhil.log.record.ring`) becomes, per topic present, one ``(n, 4 + size)`` byte matrix of
CDR payloads in ticket order: a topic record's body as it is, a tick record's region of
that topic with the tick's ``t`` in front (or the region's own ``t`` for the topics of
``TICK_OWN_TIME``) — byte for byte what the topic record of the same values gives.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from functools import cache
from typing import Any

import numpy as np

from ..topics import CDR_HEADER, RECORDED, TOPIC_BY_KEY
from .ring import KIND_TICK, RING_TICK_TOPICS, TICK_OFFSETS, TICK_OWN_TIME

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


@cache
def _layout(key: str) -> tuple[int, np.dtype[np.void], tuple[str, ...], tuple[bool, ...],
                               tuple[int, ...]]:
    """Tick topic ``key``: its topic index, its payload as one packed record (the CDR
    header, then its fields), its field names, which are float64, their offsets."""
    spec = TOPIC_BY_KEY[key]
    body = spec.dtype
    assert body.names is not None and body.fields is not None
    dtype = np.dtype({"names": ["_cdr", *body.names],
                      "formats": ["V4", *(body.fields[n][0] for n in body.names)],
                      "offsets": [0, *(4 + int(body.fields[n][1]) for n in body.names)],
                      "itemsize": 4 + body.itemsize})
    return (RECORDED.index(spec), dtype, tuple(body.names),
            tuple(body.fields[n][0] == np.float64 for n in body.names),
            tuple(4 + int(body.fields[n][1]) for n in body.names))


def tick_payloads(keys: Sequence[str], t: np.ndarray, parts: Mapping[str, Sequence[Any]]
                  ) -> list[tuple[int, np.ndarray]]:
    """``(topic index, payloads)`` of ``len(t)`` ticks of the tick topics ``keys``, built
    from columns as :meth:`pendhil.log.record.ring.Producer.tick_rows` takes them (its
    arguments, its conversions): byte for byte what :func:`topic_payloads` gives for the
    tick records that call packs, without the ring slots in between (the inline writer's
    bulk path). Raises ValueError for topics that cannot ride in a tick and for a topic
    given another number of values than its fields."""
    unknown = [k for k in keys if k not in TICK_OFFSETS]
    if unknown or not keys:
        raise ValueError(f"tick topics must be a non-empty subset of {RING_TICK_TOPICS}, "
                         f"not {tuple(keys)!r}")
    n = len(t)
    out = []
    for key in RING_TICK_TOPICS:
        if key not in keys:
            continue
        k, dtype, names, floats, offsets = _layout(key)
        rec = np.empty(n, dtype=dtype)
        raw = rec.view(np.uint8).reshape(n, dtype.itemsize)
        raw[:, :4] = _CDR
        own = 0 if key in TICK_OWN_TIME else 1
        j = own
        if own:
            rec["t"] = t
        for col in parts[key]:
            block = np.asarray(col).reshape(n, -1)
            w = block.shape[1]
            if w > 1 and block.dtype == np.float64 and all(floats[j:j + w]) \
                    and j + w <= len(names):
                # float64 fields lie packed one after the other: one copy for the block
                raw[:, offsets[j]:offsets[j] + 8 * w] = \
                    np.ascontiguousarray(block).view(np.uint8)
                j += w
                continue
            for c in range(w):
                if j < len(names):
                    rec[names[j]] = block[:, c]
                j += 1
        if j != len(names):
            raise ValueError(f"{key}: {j - own} values per tick, not its "
                             f"{len(names) - own} fields")
        out.append((k, raw))
    return out
