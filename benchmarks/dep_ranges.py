"""The test suite at both ends of the runtime dependency ranges of pyproject.toml.

For each variant a fresh clone of the committed HEAD is installed into a fresh virtual
environment exactly as README.md's Quick start does (``pip install ".[test]"``):

* ``lowest`` — every runtime dependency (``[project].dependencies``) constrained to its
  lower bound (``name==bound``, pip's ``-c``: what ``--resolution=lowest-direct`` of
  uv would pick); the test extra resolves around them;
* ``newest`` — no constraint: what a user gets today.

Then it runs README.md's test command in each (``python -m pytest``; the tests marked
``vcan`` skip, saying why, without a SocketCAN vcan0 — .ci/vcan-tier runs them) and
prints, per variant, the versions installed and pytest's summary line. Takes a while (two
CMake builds, two suites): run it with ``nice``.

    python benchmarks/dep_ranges.py [--variant lowest|newest] [--pytest-args ARGS] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]


def lower_bounds(pyproject: Path) -> dict[str, str]:
    """{distribution name: lowest allowed version} of the runtime dependencies (the
    largest ``>=``/``==`` bound when a name is listed more than once)."""
    deps = tomllib.loads(pyproject.read_text())["project"]["dependencies"]
    out: dict[str, str] = {}
    for line in deps:
        req = Requirement(line)
        bounds = [s.version for s in req.specifier if s.operator in (">=", "==", "~=")]
        if not bounds:
            raise SystemExit(f"{req.name}: no lower bound in pyproject.toml ({line!r})")
        best = max(bounds, key=Version)
        if req.name in out:
            best = max(best, out[req.name], key=Version)
        out[req.name] = best
    return out


def run(cmd: list[str], cwd: Path | None = None, timeout: float | None = None
        ) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False,
                          timeout=timeout)


def variant(name: str, work: Path, pytest_args: list[str]) -> dict[str, object]:
    src, venv = work / f"src-{name}", work / f"venv-{name}"
    res: dict[str, object] = {"variant": name}
    proc = run(["git", "clone", "--quiet", "--no-hardlinks", str(ROOT), str(src)])
    if proc.returncode:
        raise SystemExit(f"git clone failed: {proc.stderr}")
    run([sys.executable, "-m", "venv", str(venv)])
    py = str(venv / "bin" / "python")
    bounds = lower_bounds(src / "pyproject.toml")
    install = [py, "-m", "pip", "install", "--quiet", ".[test]"]
    if name == "lowest":
        constraints = work / "lowest.txt"
        constraints.write_text("".join(f"{n}=={v}\n" for n, v in bounds.items()))
        install += ["-c", str(constraints)]
    t0 = time.monotonic()
    proc = run(install, cwd=src)
    res["install_s"] = round(time.monotonic() - t0, 1)
    if proc.returncode:
        res["install"] = "failed"
        res["error"] = (proc.stdout + proc.stderr)[-3000:]
        return res
    res["install"] = "ok"
    names = json.dumps(sorted(bounds))
    proc = run([py, "-c", "import json, importlib.metadata as m; "
                f"print(json.dumps({{n: m.version(n) for n in {names}}}))"])
    res["versions"] = json.loads(proc.stdout)
    t0 = time.monotonic()
    # a machine of its own: no FMU cached by another checkout (XDG_CACHE_HOME, see
    # pendhil.fmu) and no OPENBLAS_CORETYPE/NPY_DISABLE_CPU_FEATURES of the caller's
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "PYTHONPATH")}
    env["XDG_CACHE_HOME"] = str(work / f"cache-{name}")
    proc = subprocess.run([py, "-m", "pytest", "-q", "-p", "no:cacheprovider", *pytest_args],
                          cwd=src, env=env, capture_output=True, text=True, check=False)
    res["tests_s"] = round(time.monotonic() - t0, 1)
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    summary = next((ln for ln in reversed(lines) if re.search(r"\d+ (passed|failed)", ln)),
                   lines[-1] if lines else "(no output)")
    res["pytest_rc"] = proc.returncode
    res["summary"] = summary.strip("= ")
    res["failed"] = [ln for ln in lines if ln.startswith(("FAILED", "ERROR"))][:30]
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variant", choices=["lowest", "newest"], action="append")
    ap.add_argument("--pytest-args", default="",
                    help='more arguments for pytest (default none: the README\'s command)')
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    results = []
    with tempfile.TemporaryDirectory(prefix="pendhil-dep-ranges-") as tmp:
        for name in args.variant or ["lowest", "newest"]:
            r = variant(name, Path(tmp), shlex.split(args.pytest_args))
            results.append(r)
            if not args.json:
                print(f"== {name}: install {r['install']} ({r['install_s']} s)")
                if r["install"] != "ok":
                    print(r["error"])
                    continue
                print("   " + ", ".join(f"{k} {v}" for k, v in r["versions"].items()))
                print(f"   python -m pytest {args.pytest_args}: {r['summary']} "
                      f"({r['tests_s']} s)")
                for line in r["failed"]:
                    print("   " + line)
            sys.stdout.flush()
    if args.json:
        print(json.dumps(results, indent=2))
    return 0 if all(r.get("pytest_rc") == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
