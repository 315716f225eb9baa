"""No module reaches into another module's private members.

Every module under ``src/pendhil`` is read from its syntax tree. A private name is one
with a single leading underscore (``_k``; dunder names such as ``__class__`` are not
private). A module *owns* the private names it defines: module-level functions, classes
and assignments, the methods and class attributes of its classes, and every
``self._x = …`` / ``cls._x = …`` its methods assign (also within a tuple target:
``self._a, self._b = …``). A *reach* is

- ``from pendhil.x import _name`` (relative or absolute), or
- ``obj._name`` / ``getattr(obj, "_name")`` where ``obj`` is not ``self`` or ``cls``, the
  module does not own ``_name`` and another pendhil module does.

Without type inference a name owned by both modules is taken as the module's own (a
reach can hide behind it; it cannot be invented), and a private of a foreign library
(``sys._getframe``) is not this test's business.

:data:`ALLOWED` lists known reaches as debt; it is empty (issue 23 rebuilt the classes
around narrow interfaces) and stays so: the test fails on a reach not in the list and on
an entry that no longer reaches.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "pendhil"

#: (file relative to src/pendhil, private name) of every known reach. Empty since issue 23
#: gave the owners narrow public interfaces (the native loop's hand-over: FmuPlant.step_path
#: / stepped, FmuRig.force, WireSensors.channels, the blocks' and the estimator's snapshot
#: / restore and law, FmuBlock.state / resume, ControllerFmu.calls, SimSession.new_trace /
#: result, DelayedRig.pending). Never add one: give the owner a public member instead.
ALLOWED: set[tuple[str, str]] = set()


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _owned(tree: ast.Module) -> set[str]:
    """The private names a module defines (module level, class members, self._x = …)."""
    owned: set[str] = set()

    def targets(node: ast.AST) -> list[ast.expr]:
        if isinstance(node, ast.Assign):
            return list(node.targets)
        if isinstance(node, ast.AnnAssign | ast.AugAssign):
            return [node.target]
        return []

    def names(t: ast.expr) -> list[str]:
        if isinstance(t, ast.Name):
            return [t.id]
        if isinstance(t, ast.Tuple | ast.List):
            return [n for e in t.elts for n in names(e)]
        return []

    for node in tree.body:  # module level
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            owned.add(node.name)
        for t in targets(node):
            owned.update(names(t))
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):  # class attributes and methods
            for item in node.body:
                if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                    owned.add(item.name)
                for t in targets(item):
                    owned.update(names(t))
    def attributes(t: ast.expr) -> list[ast.Attribute]:  # self._a, self._b = … too
        if isinstance(t, ast.Tuple | ast.List):
            return [a for e in t.elts for a in attributes(e)]
        if isinstance(t, ast.Starred):
            return attributes(t.value)
        return [t] if isinstance(t, ast.Attribute) else []

    for method, me in _methods(tree):  # self._x = … / cls._x = … in a method
        for node in ast.walk(method):
            for t in targets(node):
                for a in attributes(t):
                    if isinstance(a.value, ast.Name) and a.value.id == me:
                        owned.add(a.attr)
    return {n for n in owned if _private(n)}


def _methods(tree: ast.Module) -> list[tuple[ast.FunctionDef | ast.AsyncFunctionDef, str]]:
    """Every function defined in a class body, with the name of its first parameter
    (self, cls). A module-level ``def f(self: Runner)`` is not a method: its ``self`` is
    an object of another class like any other."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef):
                    args = item.args.posonlyargs + item.args.args
                    if args and not any(isinstance(d, ast.Name) and d.id == "staticmethod"
                                        for d in item.decorator_list):
                        out.append((item, args[0].arg))
    return out


def _accesses(tree: ast.Module) -> list[tuple[int, str, str]]:
    """(line, kind, name) of every private name the module imports or reads off an
    object other than self/cls."""
    out: list[tuple[int, str, str]] = []
    own = {id(n) for m, me in _methods(tree) for n in ast.walk(m)
           if isinstance(n, ast.Name) and n.id == me}

    def mine(e: ast.expr) -> bool:  # the self/cls of the method it is read in
        return id(e) in own

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            pendhil = node.level > 0 or (node.module or "").split(".")[0] == "pendhil"
            out += [(node.lineno, "import", a.name) for a in node.names
                    if pendhil and _private(a.name)]
        elif isinstance(node, ast.Attribute) and _private(node.attr):
            if not mine(node.value):
                out.append((node.lineno, "attribute", node.attr))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id in ("getattr", "setattr", "hasattr") and len(node.args) >= 2
              and isinstance(node.args[1], ast.Constant) and isinstance(node.args[1].value, str)
              and _private(node.args[1].value)):
            if not mine(node.args[0]):
                out.append((node.lineno, "attribute", node.args[1].value))
    return out


def reaches(root: Path) -> dict[tuple[str, str], list[int]]:
    """(file, private name) → lines, for every reach of a module under ``root`` into
    another module's private members."""
    trees = {p.relative_to(root).as_posix(): ast.parse(p.read_text(encoding="utf-8"))
             for p in sorted(root.rglob("*.py"))}
    owned = {f: _owned(t) for f, t in trees.items()}
    found: dict[tuple[str, str], list[int]] = {}
    for f, tree in trees.items():
        others = set().union(*(o for g, o in owned.items() if g != f))
        for line, kind, name in _accesses(tree):
            if kind == "import" or (name not in owned[f] and name in others):
                found.setdefault((f, name), []).append(line)
    for lines in found.values():
        lines.sort()
    return found


def test_no_module_reaches_into_another_modules_privates() -> None:
    found = reaches(SRC)
    new = {k: v for k, v in found.items() if k not in ALLOWED}
    assert not new, (
        "private members of another module used (give the owner a public method or "
        "attribute instead):\n" + "\n".join(
            f"  src/pendhil/{f}:{','.join(map(str, lines))}: {name}"
            for (f, name), lines in sorted(new.items())))
    gone = sorted(k for k in ALLOWED if k not in found)
    assert not gone, f"no longer reached: delete these entries from ALLOWED: {gone}"


def _write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text, encoding="utf-8")
    return root


def test_a_planted_reach_is_found(tmp_path: Path) -> None:
    root = _write(tmp_path, {
        "owner.py": (
            "_TABLE = {}\n"
            "def _helper(): pass\n"
            "class Runner:\n"
            "    _slots_used = 0\n"
            "    def __init__(self):\n"
            "        self._k = 0\n"
            "        self._enc, [self._pres, *self._rest] = 1, [2, 3]\n"
            "    def _cycle(self):\n"
            "        self._k += 1\n"
            "        return self._helper_of_self()\n"
        ),
        "sub/driver.py": (
            "from ..owner import _helper, Runner\n"
            "from pendhil.owner import _TABLE\n"
            "def drive(r: Runner):\n"
            "    r._cycle()\n"
            "    n = r._k + Runner._slots_used\n"
            "    return getattr(r, '_k'), n\n"
            "def result(self: Runner):\n"  # a method in another file, not a method
            "    return self._k\n"
            "def frames(r: Runner):\n"  # privates assigned as a tuple are owned too
            "    return r._enc, r._pres, r._rest\n"
        ),
    })
    assert reaches(root) == {
        ("sub/driver.py", "_helper"): [1],
        ("sub/driver.py", "_TABLE"): [2],
        ("sub/driver.py", "_cycle"): [4],
        ("sub/driver.py", "_k"): [5, 6, 8],
        ("sub/driver.py", "_slots_used"): [5],
        ("sub/driver.py", "_enc"): [10],
        ("sub/driver.py", "_pres"): [10],
        ("sub/driver.py", "_rest"): [10],
    }


def test_own_privates_self_cls_dunders_and_foreign_libraries_are_not_reaches(
        tmp_path: Path) -> None:
    root = _write(tmp_path, {
        "owner.py": (
            "class Runner:\n"
            "    def __init__(self):\n"
            "        self._k = 0\n"
        ),
        "other.py": (
            "import sys\n"
            "from os import _exit\n"  # a foreign library's private: not ours to judge
            "_cache = {}\n"
            "class Peer:\n"
            "    _count = 0\n"
            "    def __init__(self):\n"
            "        self._k = 1\n"  # owns _k too: peer._k is this module's own
            "    @classmethod\n"
            "    def make(cls):\n"
            "        cls._count += 1\n"
            "        return cls._count\n"
            "    def merge(self, peer: 'Peer'):\n"
            "        return peer._k + self._k + other_module_level()\n"
            "def other_module_level():\n"
            "    frame = sys._getframe()\n"
            "    return len(_cache), frame.f_code.__class__.__name__, _exit\n"
        ),
    })
    assert reaches(root) == {}
