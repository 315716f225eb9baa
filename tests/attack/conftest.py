"""The attack tier: every bad input and fault of issue 21 (Sweeps, Files, Tracebacks),
replayed through the real command line in a subprocess, asserting the right answer:
the exit code, ONE ``pendhil: error:`` line naming the problem (never a traceback), and
nothing recorded lost. The ``pendhil`` fixture (the CLI in a subprocess) is
tests/conftest.py's.

A full or read-only disk is a real one: a tiny tmpfs mounted for the test (root with
``mount``; otherwise those tests skip, saying so).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest


@pytest.fixture
def tiny_fs(tmp_path: Path) -> Iterator[Callable[..., Path]]:
    """``tiny_fs(size="64k", ro=False)``: a fresh tmpfs of that size (a real ENOSPC when
    it fills, EROFS when read-only), unmounted at the end."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("a real full/read-only disk needs root and mount (a tmpfs)")
    mounted: list[Path] = []

    def make(size: str = "64k", ro: bool = False) -> Path:
        d = tmp_path / f"fs-{uuid.uuid4().hex[:6]}"
        d.mkdir()
        if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs",
                           str(d)]).returncode:
            pytest.skip("cannot mount a tmpfs here")
        mounted.append(d)
        if ro:
            subprocess.run(["mount", "-o", "remount,ro", str(d)], check=True)
        return d

    yield make
    for d in reversed(mounted):
        subprocess.run(["umount", "-l", str(d)], check=False)
