"""The package's layers: no module imports a higher layer, at the top or inside a function.

Every import of every module under ``src/pendhil`` is read from its syntax tree (so the
lazy imports inside functions count too) and mapped to the top-level unit it names
(``pendhil.can``, ``pendhil.loop`` …). A unit may import only units of a LOWER rank; units
of the same rank do not import each other.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "pendhil"

#: The allowed order, lowest first. A unit imports only units of a lower rank.
LAYERS: list[tuple[str, ...]] = [
    ("errors", "jsonout", "names", "_fmu"),  # leaves
    ("loop", "fmu"),                         # the loop protocols; where the FMU is
    ("designcache", "clib"),                 # design results cached on disk; the C library
    ("plant",),                              # plant parameters, the linear model
    ("design", "metrics"),                   # gains and pole checks; array metrics
    ("control", "stream"),                   # blocks, estimators; bounded per-cycle records
    ("can", "plots"),                        # the wire contract, codec, rigs; figures
    ("log", "paper"),                        # session logs; the paper's numbers
    ("scenario",),                           # scenario spec and the one way a run is built
    ("cosim",),                              # the FMU plant and co-simulation sessions
    ("export",),                             # the controller FMU and the SSP system
    ("hil", "sweep"),                        # the HIL runner and sessions; sweeps
    ("commands",),                           # one module per sub-command
    ("cli",),                                # the command line
    ("__main__",),                           # python -m pendhil
]
RANK = {unit: i for i, units in enumerate(LAYERS) for unit in units}


def _unit(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "pendhil":
        return None
    return parts[1] if len(parts) > 1 else ""  # "" is the package itself (__version__)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in the file, nested ones included."""
    rel = path.relative_to(SRC.parent).with_suffix("")
    package = list(rel.parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                names = [".".join(base + ([node.module] if node.module else []))]
                if not node.module:  # from . import x: x may be a module
                    names = [".".join([*base, a.name]) for a in node.names]
            else:
                names = [node.module or ""]
            out += [(node.lineno, n) for n in names]
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
    return out


def _modules() -> list[Path]:
    return sorted(SRC.rglob("*.py"))


def test_every_unit_has_a_layer() -> None:
    units = {p.relative_to(SRC).parts[0].removesuffix(".py") for p in _modules()}
    units.discard("__init__")
    assert units <= set(RANK), f"not in LAYERS: {sorted(units - set(RANK))}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_no_module_imports_a_higher_layer(path: Path) -> None:
    own = path.relative_to(SRC).parts[0].removesuffix(".py")
    if own == "__init__":
        return
    bad = []
    for line, module in _imports(path):
        unit = _unit(module)
        if unit is None or unit == "" or unit == own:
            continue
        if not ((SRC / unit).is_dir() or (SRC / f"{unit}.py").is_file()):
            continue  # a name of the package itself (``from . import __version__``)
        if RANK[unit] >= RANK[own]:
            bad.append(f"line {line}: {module} (layer {RANK[unit]} >= {own}'s {RANK[own]})")
    assert not bad, f"{path.relative_to(SRC)} imports upwards:\n" + "\n".join(bad)
