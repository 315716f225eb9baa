"""Helpers of the attack tier (tests/attack): the CLI in a subprocess and its answer."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


@dataclass
class Result:
    rc: int
    out: str
    err: str

    @property
    def errors(self) -> list[str]:
        return [ln for ln in self.err.replace("\r", "\n").splitlines()
                if ln.startswith("pendhil: error:")]

    def one_error(self, *words: str) -> str:
        """The one error line, which names every word; no traceback anywhere."""
        assert "Traceback" not in self.err and "Traceback" not in self.out, self.err
        assert len(self.errors) == 1, self.err
        for w in words:
            assert w in self.errors[0], (w, self.errors[0])
        return self.errors[0]


def env(**extra: str) -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT / "src")
    e.update(extra)
    return e


def cli_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "pendhil", *args]
