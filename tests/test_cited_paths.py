"""Every repository path the docs, sources and tests cite exists.

A moved test file cited in a modelDescription.xml comment, a README pointing at a
benchmark that was renamed: the reader follows the reference and finds nothing. This
test collects every ``tests/…``, ``benchmarks/…``, ``src/pendhil/…``, ``fmu/…``,
``native/…``, ``drivers/…`` and ``docs/…`` path with a file suffix from the project's text
files and fails on each that does not exist in the checkout.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: a path relative to the repository root, ending in a file suffix we ship
CITED = re.compile(r"(?<![\w/.-])((?:tests|benchmarks|src/pendhil|fmu|native|drivers|docs)/"
                   r"[A-Za-z0-9_./-]+\.(?:py|md|c|h|toml|dbc|xml|txt|json|yaml))")
SOURCES = ("README.md", "ARCHITECTURE.md", "logs/README.md", "docs", "src", "fmu", "native",
           "benchmarks", "drivers", "tests")
SUFFIXES = {".py", ".md", ".c", ".h", ".xml", ".txt", ".toml", ".html", ".dbc", ".yaml"}


def _texts() -> list[Path]:
    files: list[Path] = []
    for name in SOURCES:
        p = ROOT / name
        if p.is_file():
            files.append(p)
        elif p.is_dir():
            files.extend(f for f in sorted(p.rglob("*"))
                         if f.is_file() and f.suffix in SUFFIXES and ".cache" not in f.parts
                         and "__pycache__" not in f.parts)
    return files


def _cited(files: list[Path]) -> dict[str, list[str]]:
    cited: dict[str, list[str]] = {}
    for f in files:
        for n, line in enumerate(f.read_text(errors="replace").splitlines(), 1):
            for m in CITED.finditer(line):
                cited.setdefault(m.group(1).rstrip("."), []).append(
                    f"{f.relative_to(ROOT)}:{n}")
    return cited


def test_the_pattern_finds_a_cited_path_and_a_missing_one(tmp_path: Path) -> None:
    gone = "tests/" + "test_gone.py"  # not written whole: this file is scanned too
    doc = tmp_path / "x.md"
    doc.write_text(f"see tests/fmu/test_fmu.py and ({gone} checks it), src/pendhil/fmu.py.\n")
    found = {m.group(1).rstrip(".") for m in CITED.finditer(doc.read_text())}
    assert found == {"tests/fmu/test_fmu.py", gone, "src/pendhil/fmu.py"}
    assert not (ROOT / gone).exists()


def test_every_cited_path_exists() -> None:
    cited = _cited(_texts())
    assert len(cited) > 20  # the scan reads the project, not an empty tree
    missing = {p: where for p, where in cited.items() if not (ROOT / p).exists()}
    assert not missing, "cited but not in the repository:\n" + "\n".join(
        f"  {p}  (cited at {', '.join(w[:3])})" for p, w in sorted(missing.items()))
