"""What the test modules import: never benchmarks/, never another test module, never an
optional package at module level.

* A test imports what it shares with a benchmark from ``tests/helpers`` (or ``pendhil``):
  no test module puts ``benchmarks/`` on ``sys.path`` or imports a module named like one
  of benchmarks/.
* What two test modules share lives in ``tests/helpers`` (or a ``conftest.py``): no test
  module imports a ``test_*`` module (importing one runs its module level and ties two
  tests' files together).
* The optional packages — the ``test`` extra of pyproject.toml minus the dependencies and
  the tools (pytest, ruff, mypy) — are independent oracles some tests use. A test module
  imports one inside the test or fixture that needs it, with ``pytest.importorskip``: a
  host without it skips those tests, naming the package, instead of failing to collect
  the module (and losing every other test in it). Module level includes ``if``/``try``
  blocks there, and a module-level ``pytest.importorskip``.

Read from the syntax trees of every ``.py`` under tests/ but ``tests/data`` (inputs: the
pythonfmu plant's source is pythonfmu's). The import names of a distribution are the ones
``importlib.metadata`` reports for it, else its name with ``-`` as ``_``.
"""

from __future__ import annotations

import ast
import re
import tomllib
from importlib import metadata
from pathlib import Path

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
BENCHMARKS = ROOT / "benchmarks"
#: tools in the test extra, not oracles (pytest is imported by every test module)
TOOLS = {"pytest", "ruff", "mypy"}


def _names(requirement: str) -> tuple[str, list[str]]:
    """(distribution name, the names of its extras) of a requirement string."""
    m = re.match(r"\s*([A-Za-z0-9_.-]+)\s*(?:\[([^\]]*)\])?", requirement)
    assert m is not None, requirement
    extras = [e.strip() for e in (m.group(2) or "").split(",") if e.strip()]
    return m.group(1).lower().replace("_", "-"), extras


def optional_modules() -> set[str]:
    """The top-level import names of the optional test packages."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = {_names(r)[0] for r in project["dependencies"]}
    dists: set[str] = set()
    for req in project["optional-dependencies"]["test"]:
        name, extras = _names(req)
        if name in core or name in TOOLS:
            continue
        dists.add(name)
        dists.update(e.lower() for e in extras)  # dask[distributed]: distributed too
    by_dist: dict[str, set[str]] = {}
    for module, owners in metadata.packages_distributions().items():
        for d in owners:
            by_dist.setdefault(d.lower().replace("_", "-"), set()).add(module)
    modules: set[str] = set()
    for d in dists:
        modules |= {m for m in by_dist.get(d, set()) if not m.startswith("_")} or \
            {d.replace("-", "_")}
    return modules


def _module_level(tree: ast.Module) -> list[ast.stmt]:
    """The statements that run when the module is imported (into if/try/with blocks)."""
    out: list[ast.stmt] = []
    todo: list[ast.stmt] = list(tree.body)
    while todo:
        node = todo.pop(0)
        out.append(node)
        if isinstance(node, ast.If | ast.Try | ast.With):
            for field in ("body", "orelse", "finalbody"):
                todo.extend(getattr(node, field, []))
            for handler in getattr(node, "handlers", []):
                todo.extend(handler.body)
    return out


def _is_importorskip(node: ast.AST) -> bool:
    return isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
        node.func.attr == "importorskip"


def _is_sys_path_call(node: ast.AST) -> bool:
    """``sys.path.insert(…)``, ``sys.path.append(…)``, ``sys.path.extend(…)``."""
    return isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
        node.func.attr in ("insert", "append", "extend") and \
        ast.unparse(node.func.value) == "sys.path"


def problems(source: str, optional: set[str], benchmark_modules: set[str]) -> list[str]:
    """What a test module's source does wrong (line: what)."""
    tree = ast.parse(source)
    found: list[str] = []
    for node in ast.walk(tree):  # benchmarks: anywhere in the module
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if node.level == 0 else []
            for n in names:
                if n.split(".")[0] in benchmark_modules:
                    found.append(f"{node.lineno}: imports the benchmark module {n}")
                elif n.split(".")[-1].startswith("test_"):
                    found.append(f"{node.lineno}: imports the test module {n}")
        if _is_sys_path_call(node) and any(
                isinstance(c, ast.Constant) and c.value == "benchmarks"
                for c in ast.walk(node)):
            found.append(f"{node.lineno}: puts benchmarks/ on sys.path")
    for node in _module_level(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if node.level == 0 else []
            for n in names:
                if n.split(".")[0] in optional:
                    found.append(f"{node.lineno}: imports the optional {n} at module level")
        if isinstance(node, ast.If | ast.Try | ast.With | ast.FunctionDef |
                      ast.AsyncFunctionDef | ast.ClassDef):
            continue  # their module-level statements are listed themselves; bodies run later
        if any(_is_importorskip(sub) for sub in ast.walk(node)):
            found.append(f"{node.lineno}: pytest.importorskip at module level")
    return found


def _test_sources() -> list[Path]:
    return sorted(p for p in TESTS.rglob("*.py")
                  if "data" not in p.relative_to(TESTS).parts[:1])


def test_the_optional_packages_are_known():
    # the names the rest of this file relies on: a renamed extra must not empty the set
    assert {"control", "can_remote", "mcap_ros2", "rosbags", "libcosimpy", "pythonfmu",
            "pandas", "polars", "duckdb", "asammdf", "dask", "distributed"} <= \
        optional_modules()
    assert not {"pytest", "numpy", "fmpy", "pyarrow", "can", "mcap"} & optional_modules()


def test_no_test_module_imports_benchmarks_a_test_module_or_an_optional_package_early():
    optional = optional_modules()
    bench = {p.stem for p in BENCHMARKS.glob("*.py")}
    bad = {str(p.relative_to(ROOT)): found for p in _test_sources()
           if (found := problems(p.read_text(), optional, bench))}
    assert bad == {}, bad


def test_a_planted_module_level_import_and_a_benchmark_import_are_found():
    planted = '''
import sys
from pathlib import Path

import control
import pytest

pd = pytest.importorskip("pandas")
try:
    from rosbags.highlevel import AnyReader
except ImportError:
    AnyReader = None
sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
import crash_loss
from test_fmu import Instance


def test_fine():
    ct = pytest.importorskip("control")
    import rosbags
    from fmu.test_fmu_rebuild import rebuild
'''
    found = problems(planted, {"control", "pandas", "rosbags"}, {"crash_loss"})
    lines = sorted(int(f.split(":")[0]) for f in found)
    assert lines == [5, 8, 10, 13, 14, 15, 21], found
