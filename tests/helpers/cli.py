"""``pendhil`` in a subprocess: the command, its environment and its answer."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"


def cli_env(**extra: str) -> dict[str, str]:
    """This process's environment with ``PYTHONPATH`` at the checkout's src/ (the
    package under test, not an installed one), then ``extra``."""
    return {**os.environ, "PYTHONPATH": str(SRC), **extra}


def cli_cmd(*args: str) -> list[str]:
    """The command line of ``pendhil ARGS`` run by this interpreter."""
    return [sys.executable, "-m", "pendhil", *args]


def run_cli(*args: str, env: dict[str, str] | None = None, timeout: float = 300,
            **kw: Any) -> subprocess.CompletedProcess[str]:
    """Run ``pendhil ARGS`` to its end (at most ``timeout`` s), its output captured as
    text; ``env`` adds to `cli_env`, ``kw`` goes to `subprocess.run`."""
    return subprocess.run(cli_cmd(*args), capture_output=True, text=True,
                          env=cli_env(**(env or {})), timeout=timeout, **kw)


@dataclass
class Result:
    """A finished ``pendhil``: exit code, stdout, stderr."""

    rc: int
    out: str
    err: str

    @property
    def errors(self) -> list[str]:
        """The ``pendhil: error:`` lines of stderr."""
        return [ln for ln in self.err.replace("\r", "\n").splitlines()
                if ln.startswith("pendhil: error:")]

    def one_error(self, *words: str) -> str:
        """The one error line, which names every word; no traceback anywhere."""
        assert "Traceback" not in self.err and "Traceback" not in self.out, self.err
        assert len(self.errors) == 1, self.err
        for w in words:
            assert w in self.errors[0], (w, self.errors[0])
        return self.errors[0]
