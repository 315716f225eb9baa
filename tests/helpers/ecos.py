"""Ecos (ecospy) without litter: it unpacks every SSP it loads into
``$TMPDIR/ecos_ssp_<uuid>`` and never removes it (some 400 such folders in /tmp after a
few days of test runs)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager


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
