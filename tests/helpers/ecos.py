"""Ecos (ecospy) without litter: it unpacks every SSP it loads into
``$TMPDIR/ecos_ssp_<uuid>`` and never removes it (some 400 such folders in /tmp after a
few days of test runs)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any


@contextmanager
def ecos_scratch() -> Iterator[str]:
    """TMPDIR pointed at a temporary folder of ours for the block (what Ecos unpacks goes
    there), removed with it afterwards; TMPDIR restored."""
    before = os.environ.get("TMPDIR")
    with tempfile.TemporaryDirectory(prefix="pendhil-ecos-") as d:
        os.environ["TMPDIR"] = d
        try:
            yield d
        finally:
            if before is None:
                os.environ.pop("TMPDIR", None)
            else:
                os.environ["TMPDIR"] = before


def ecos_steps(make: Callable[[], Any], parameter_set: str, n: int,
               names: Sequence[str], check: Callable[[Any], None] | None = None
               ) -> list[tuple[float, ...]]:
    """``n`` steps of the Ecos simulation ``make()`` builds (inside :func:`ecos_scratch`),
    initialised with ``parameter_set`` (then ``check(sim)``), the reals ``names`` after
    each; terminated and freed."""
    with ecos_scratch():
        sim = make()
        try:
            sim.init(parameter_set=parameter_set)
            if check is not None:
                check(sim)
            out = []
            for _ in range(n):
                sim.step()
                out.append(tuple(sim.get_real(name) for name in names))
            sim.terminate()
        finally:
            sim.free()
    return out
