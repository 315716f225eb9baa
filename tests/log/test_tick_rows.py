"""Recorder.tick_rows (the native loop's bulk path) fills the ring with exactly the slots
the per-tick writer packs for the same values, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest

from pendhil.log.record.ring import U64, Producer, ring_size


def _values(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {"t": np.arange(n) * 0.001, "outputs": rng.normal(size=(n, 9)),
            "tm": np.where(rng.random(n) < 0.1, np.nan, np.arange(n) * 0.001 - 2e-4),
            "meas": rng.normal(size=(n, 3)), "valid": rng.integers(0, 2, n),
            "xhat": rng.normal(size=(n, 6)), "ureq": rng.normal(size=n),
            "uap": rng.normal(size=n), "w": rng.normal(size=n),
            "flags": rng.integers(0, 32, n)}


@pytest.mark.parametrize("keys", [("plant", "measurement", "estimate", "controller"),
                                  ("plant", "measurement", "controller")])
def test_tick_rows_equal_the_tick_writer_byte_for_byte(keys) -> None:
    n = 1500  # several pieces, and more than the ring's margin
    v = _values(n, np.random.default_rng(7))
    tm = np.where(v["tm"] == v["tm"], v["tm"], v["t"])
    one, bulk = bytearray(ring_size(1 << 12)), bytearray(ring_size(1 << 12))
    p1, p2 = Producer(one, 1 << 12), Producer(bulk, 1 << 12)
    w = p1.tick_writer(keys)
    for i in range(n):
        args: list[object] = [float(v["t"][i]), tuple(v["outputs"][i].tolist()),
                              float(tm[i]), *v["meas"][i].tolist(), bool(v["valid"][i])]
        if "estimate" in keys:
            args.append(v["xhat"][i].tolist())
        args += [float(v["ureq"][i]), float(v["uap"][i]), float(v["w"][i]),
                 int(v["flags"][i])]
        w(*args)
    parts = {"plant": (v["outputs"],), "measurement": (tm, v["meas"], v["valid"]),
             "estimate": (v["xhat"],),
             "controller": (v["ureq"], v["uap"], v["w"], v["flags"])}
    p2.tick_rows(keys, v["t"], {k: parts[k] for k in keys})
    assert p1.state[:3] == p2.state[:3] == [n, (1 << 12) - 256, 0]
    assert one == bulk
    # the ring wraps at 4096 slots: once the consumer has taken the first ticks, more
    # ticks land on the same slots the same way
    for buf in (one, bulk):
        U64.pack_into(buf, 0, n)  # the consumer's count of released slots
    for _ in range(3000):
        w(*args)
    rows = {k: tuple(np.repeat(c.reshape(n, -1)[-1:], 3000, axis=0) for c in parts[k])
            for k in keys}
    p2.tick_rows(keys, np.full(3000, v["t"][-1]), rows)
    assert p1.state[:3] == p2.state[:3] == [n + 3000, n + (1 << 12) - 256, 0]
    assert one == bulk


def test_tick_rows_refuses_unknown_topics_and_wrong_widths() -> None:
    p = Producer(bytearray(ring_size(1 << 10)), 1 << 10)
    with pytest.raises(ValueError, match="non-empty subset"):
        p.tick_rows(("can",), np.zeros(2), {})
    with pytest.raises(ValueError, match="controller: 3 values per tick, not its 4"):
        p.tick_rows(("controller",), np.zeros(2), {"controller": (np.zeros((2, 3)),)})
