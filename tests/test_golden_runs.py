"""Before/after comparison of whole runs: the CLI's JSON must not change under a refactor.

Each case runs one ``pendhil sim``/``pendhil hil --lockstep`` command in-process and compares
its JSON document with the file recorded in ``tests/golden`` — every key, every float exactly.
``python tests/test_golden_runs.py --regenerate`` rewrites the files (a deliberate change of
behaviour only; see tests/golden/README.md).
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path
from typing import Any

import pytest

from pendhil.cli import main

GOLDEN = Path(__file__).resolve().parent / "golden"

SIM_SCENARIOS = ["default", "friction", "measured-output", "paper-fig6", "paper-fig7",
                 "paper-fig8", "saturation"]
CASES: dict[str, list[str]] = {
    **{f"sim-{s}": ["sim", "--scenario", s, "--json", "--no-log", "--no-plot"]
       for s in SIM_SCENARIOS},
    **{f"hil-{s}": ["hil", "--lockstep", "--json", "--no-log", "--scenario", s]
       for s in ("default", "measured-output", "friction")},
    "hil-default-faults": ["hil", "--lockstep", "--json", "--no-log", "--fault",
                           "drop:encoder@2-4,p=0.3", "delay:pressure@1,d=0.0025",
                           "--seed", "3"],
}


def run_case(argv: list[str]) -> tuple[int, Any]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        rc = main(argv)
    return rc, json.loads(out.getvalue())


def diff(a: Any, b: Any, path: str = "") -> list[str]:
    """Every place where two JSON documents differ (exact, floats included)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'golden' if k in a else 'new'}")
            else:
                out += diff(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in diff(x, y, f"{path}[{i}]")]
    return [] if (a == b and type(a) is type(b)) else [f"{path}: {a!r} != {b!r}"]


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_run_output_is_unchanged(case: str) -> None:
    golden = json.loads((GOLDEN / f"{case}.json").read_text())
    _, new = run_case(CASES[case])
    problems = diff(golden, new)
    assert not problems, f"{case}: {len(problems)} differences:\n" + "\n".join(problems[:40])


if __name__ == "__main__":
    if "--regenerate" in sys.argv:
        for name, argv in CASES.items():
            _, doc = run_case(argv)
            (GOLDEN / f"{name}.json").write_text(json.dumps(doc, indent=2) + "\n")
            print("wrote", name)
