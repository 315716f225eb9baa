"""Where the FMUs are, and how to (re)build them from source: the plant
``PneumaticPendulum.fmu``, the controller template ``StatePIController.fmu`` (zero
gains; ``pendhil export controller`` writes a designed copy) and the disturbance schedule
template ``DisturbanceSchedule.fmu`` (no pulse; ``pendhil export system`` writes a
scenario's), each as FMI 2.0 and as its FMI 3.0 twin (``fmi3/``), all six from one CMake
build of ``fmu/``.

One resolver, :func:`resolve`, finds each of the six; the first that applies wins:

1. Its environment variable — ``PENDHIL_FMU``, ``PENDHIL_FMU3`` (plant, FMI 2.0 / 3.0),
   ``PENDHIL_CONTROLLER_FMU``, ``PENDHIL_CONTROLLER_FMU3`` (controller template),
   ``PENDHIL_DISTURBANCE_FMU``, ``PENDHIL_DISTURBANCE_FMU3`` (schedule template): an
   explicit path, used as it is; it must name an existing file.
2. The FMU written by :func:`build` (``pendhil fmu build``) to
   ``$XDG_CACHE_HOME/pendhil/<version>/`` (``~/.cache/pendhil/<version>/`` when
   ``XDG_CACHE_HOME`` is unset), **if its build key matches the sources**.
3. The FMU installed with the package by ``pip install`` (``pendhil/_fmu/``), **if its
   build key matches the sources**.
4. Otherwise it is (re)built now from the sources into the cache of step 2.

The build key (:func:`source_key`) is a SHA-256 over every file of the FMU source tree
(``fmu/``: the model folders, the shared FMI glue, the headers, CMakeLists — whatever is
there, build folders and binaries excepted) and the CMake build type. :func:`build` writes
it beside each FMU (``<name>.key``); an installed FMU's key is that of the source copy
installed with it (``pendhil/_fmu/source``). "The sources" are :func:`source_dir`: the
repository's ``fmu/`` in a source checkout, else that installed copy. So after editing a C
file or a model description, the next use rebuilds (about 8 s) instead of loading the old
FMU; with ``build_if_missing=False`` a stale FMU is an :class:`FmuError`. When no sources
can be found at all the FMU cannot be checked: it is used with a :class:`StaleFmuWarning`.
``pendhil fmu clean`` removes the cached build.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.resources
import json
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

from . import __version__
from .errors import PendhilError

ENV_VAR = "PENDHIL_FMU"
FMU_NAME = "PneumaticPendulum.fmu"
CONTROLLER_FMU_NAME = "StatePIController.fmu"
#: a scenario's disturbance schedule (piecewise-constant F_dist, tau_dist; template: no
#: change point, ``pendhil export system`` writes a scenario's table into its start values)
DISTURBANCE_FMU_NAME = "DisturbanceSchedule.fmu"
#: the FMI 3.0 twins of both FMUs (the same model.c, the FMI 3.0 glue): in the
#: ``fmi3/`` folder of the cache and of the installed ``_fmu/``
FMI3_DIR = "fmi3"
#: the override of each FMU, by (file name, FMI major version)
ENV_VARS: dict[tuple[str, int], str] = {
    (FMU_NAME, 2): ENV_VAR, (FMU_NAME, 3): "PENDHIL_FMU3",
    (CONTROLLER_FMU_NAME, 2): "PENDHIL_CONTROLLER_FMU",
    (CONTROLLER_FMU_NAME, 3): "PENDHIL_CONTROLLER_FMU3",
    (DISTURBANCE_FMU_NAME, 2): "PENDHIL_DISTURBANCE_FMU",
    (DISTURBANCE_FMU_NAME, 3): "PENDHIL_DISTURBANCE_FMU3"}
#: the build type of the installed FMUs and of a default :func:`build`
DEFAULT_BUILD_TYPE = "Release"
#: bump when the key's recipe changes (every older key then reads as stale)
KEY_FORMAT = 1
#: not part of the key: build folders, caches and binaries inside the source tree
_SKIP_DIRS = ("build", "cmake-build", "__pycache__", ".")
_SKIP_SUFFIXES = (".fmu", ".o", ".obj", ".so", ".dll", ".dylib", ".a", ".zip", ".pyc",
                  ".key", ".tmp")


class FmuError(PendhilError):
    """The plant FMU cannot be found, built or loaded, lacks a variable, or failed in a
    call during a run (the one FMU error; ``pendhil.cosim.plant`` raises it too)."""


class StaleFmuWarning(UserWarning):
    """An FMU is used that cannot be checked against its sources (none are available)."""


def _key_files(src: Path) -> list[Path]:
    """The files of the source tree that go into the key, sorted by relative path."""
    out = []
    for path in sorted(src.rglob("*")):
        rel = path.relative_to(src)
        if any(part.startswith(_SKIP_DIRS) for part in rel.parts[:-1]):
            continue
        if path.is_file() and not rel.name.startswith(".") \
                and not rel.name.endswith(_SKIP_SUFFIXES):
            out.append(path)
    return out


def source_key(src: str | os.PathLike[str], build_type: str = DEFAULT_BUILD_TYPE) -> str:
    """The build key of the FMUs built from the source tree ``src`` with ``build_type``:
    SHA-256 (hex) over the key format, the build type and, for every file of the tree
    (sorted), its relative path and the SHA-256 of its bytes."""
    root = Path(src)
    h = hashlib.sha256(f"pendhil-fmu-key {KEY_FORMAT}\0{build_type}\0".encode())
    for path in _key_files(root):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def _key_path(fmu: Path) -> Path:
    return fmu.with_name(fmu.name + ".key")


def _write_key(fmu: Path, key: str, build_type: str, src: Path) -> None:
    staging = fmu.with_name(fmu.name + ".key.tmp")
    staging.write_text(json.dumps({"key": key, "build_type": build_type,
                                   "source": str(src)}) + "\n")
    os.replace(staging, _key_path(fmu))


def recorded_key(fmu: Path) -> tuple[str, str] | None:
    """(key, build type) that :func:`build` wrote beside ``fmu``, or None (no or a damaged
    key file: the FMU cannot be trusted)."""
    try:
        doc = json.loads(_key_path(fmu).read_text())
        return str(doc["key"]), str(doc["build_type"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def installed_file(package: str, *parts: str) -> Path | None:
    """The file ``parts`` of pendhil's installed data directory ``package`` (``_fmu``,
    ``_native``), or None: beside this module, else where ``importlib.resources`` finds
    it, else in any directory of the namespace package ``pendhil.<package>`` (editable
    installs keep CMake-installed files outside src/)."""
    here = Path(__file__).resolve().parent.joinpath(package, *parts)
    if here.is_file():
        return here
    try:
        candidate = importlib.resources.files("pendhil").joinpath(package, *parts)
        if candidate.is_file():
            return Path(str(candidate))
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError, TypeError):
        pass
    try:
        pkg = importlib.import_module(f"pendhil.{package}")
    except ImportError:
        return None
    for entry in getattr(pkg, "__path__", []):
        path = Path(entry).joinpath(*parts)
        if path.is_file():
            return path
    return None


def _installed_source() -> Path | None:
    """The source copy installed with the package (``pendhil/_fmu/source``), or None."""
    cmake = installed_file("_fmu", "source", "CMakeLists.txt")
    return None if cmake is None else cmake.parent


def cache_dir() -> Path:
    """Directory that :func:`build` writes to by default (need not exist yet)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pendhil" / __version__


def packaged_fmu(name: str = FMU_NAME) -> Path | None:
    """The FMU ``name`` installed inside the package by ``pip install``, or None."""
    return installed_file("_fmu", *Path(name).parts)


def source_dir() -> Path | None:
    """The FMU's CMake source tree: the repository's ``fmu/`` when running from a source
    checkout, else the copy installed with the package (``pendhil/_fmu/source``)."""
    repo = Path(__file__).resolve().parents[2] / "fmu"
    if (repo / "CMakeLists.txt").is_file() and (repo / "src" / "fmi2.c").is_file():
        return repo
    return _installed_source()


def resolve(name: str = FMU_NAME, fmi: int = 2, *, build_if_missing: bool = True
            ) -> tuple[Path, str]:
    """The FMU ``name`` (:data:`FMU_NAME` or :data:`CONTROLLER_FMU_NAME`) for FMI ``fmi``
    (2 or 3) by the resolution order of this module's docstring, and the step that found
    it: ``"env"``, ``"build"`` (the cache), ``"package"`` or ``"built-now"``.

    Raises :class:`FmuError` if the override names a missing file, or if no FMU that
    matches the sources exists and it cannot be built (``build_if_missing=False``, no
    sources, no CMake, a failed build).
    """
    if (name, fmi) not in ENV_VARS:
        raise FmuError(f"no FMI {fmi} FMU {name!r} (there are {FMU_NAME}, "
                       f"{CONTROLLER_FMU_NAME} and {DISTURBANCE_FMU_NAME}, FMI 2 and 3)")
    var = ENV_VARS[(name, fmi)]
    env = os.environ.get(var)
    if env:
        path = Path(env).expanduser()
        if not path.is_file():
            raise FmuError(f"{var}={env!r} does not name an existing file")
        return path.resolve(), "env"
    rel = name if fmi == 2 else f"{FMI3_DIR}/{name}"
    cached = cache_dir() / rel
    packaged = packaged_fmu(rel)
    src = source_dir()
    what = f"{name}" if fmi == 2 else f"the FMI 3.0 {name}"
    if src is None:  # nothing to check against: the FMU as it is, said so
        found = (cached, "build") if cached.is_file() else (
            (packaged, "package") if packaged is not None else None)
        if found is None:
            raise FmuError(f"no {what}: not installed with the package and not built, and "
                           "its C sources are not available to build it")
        warnings.warn(f"{found[0]} cannot be checked against its sources (none found): it "
                      "may be stale", StaleFmuWarning, stacklevel=3)
        return found
    stale = []
    if cached.is_file():
        rec = recorded_key(cached)
        if rec is not None and rec[0] == source_key(src, rec[1]):
            return cached, "build"
        stale.append(cached)
    if packaged is not None:
        installed = _installed_source()
        if installed is not None and source_key(installed) == source_key(src):
            return packaged, "package"
        stale.append(packaged)
    why = (f"{', '.join(map(str, stale))} built from other sources than {src}" if stale
           else "not installed with the package and not built")
    if not build_if_missing:
        raise FmuError(f"no current {what}: {why}; run `pendhil fmu build` (needs CMake "
                       "and a C compiler)")
    print(f"pendhil: building the FMUs from {src} ({why}) …", file=sys.stderr)
    build(source=src)
    if not cached.is_file():
        raise FmuError(f"the FMU build produced no {rel}")
    return cached, "built-now"


def fmu_path(*, build_if_missing: bool = True) -> Path:
    """Path of the plant FMU (FMI 2.0): :func:`resolve` for :data:`FMU_NAME`."""
    return resolve(FMU_NAME, 2, build_if_missing=build_if_missing)[0]


def locate(*, build_if_missing: bool = True) -> tuple[Path, str]:
    """The plant FMU (FMI 2.0) and the step that found it (:func:`resolve`)."""
    return resolve(FMU_NAME, 2, build_if_missing=build_if_missing)


def fmi3_path(name: str = FMU_NAME, *, build_if_missing: bool = True) -> tuple[Path, str]:
    """The FMI 3.0 twin of the plant (``name`` = :data:`FMU_NAME`) or of the controller
    template (:data:`CONTROLLER_FMU_NAME`) and the step that found it (:func:`resolve`)."""
    return resolve(name, 3, build_if_missing=build_if_missing)


def disturbance_template(fmi: int = 2, *, build_if_missing: bool = True) -> Path:
    """Path of the disturbance schedule template ``DisturbanceSchedule.fmu`` (FMI ``fmi``,
    no change point): :func:`resolve` for :data:`DISTURBANCE_FMU_NAME`."""
    return resolve(DISTURBANCE_FMU_NAME, fmi, build_if_missing=build_if_missing)[0]


def controller_template(*, build_if_missing: bool = True) -> Path:
    """Path of the controller FMU template ``StatePIController.fmu`` (FMI 2.0, zero
    gains): :func:`resolve` for :data:`CONTROLLER_FMU_NAME`."""
    return resolve(CONTROLLER_FMU_NAME, 2, build_if_missing=build_if_missing)[0]


#: what one build writes, relative to its output folder
_BUILT = tuple(name if fmi == 2 else f"{FMI3_DIR}/{name}" for name, fmi in ENV_VARS)


def _cmake() -> str:
    exe = shutil.which("cmake")
    if exe is None:
        raise FmuError("cmake not found on PATH: install CMake >= 3.16 (e.g. `pip install "
                       "cmake` or your system package) and a C compiler")
    return exe


def build(
    out_dir: str | os.PathLike[str] | None = None,
    *,
    source: str | os.PathLike[str] | None = None,
    build_type: str = DEFAULT_BUILD_TYPE,
    bench: bool = False,
    verbose: bool = False,
) -> Path:
    """Configure and build the FMUs with CMake; return the path of the new plant ``.fmu``.

    The FMUs go to ``out_dir`` (default :func:`cache_dir`, where :func:`resolve` finds
    them), each replaced atomically, so a reader never sees half a file, and each with
    its build key beside it (``<name>.key``, :func:`source_key`). ``source`` is the
    CMake tree (default :func:`source_dir`). With ``bench`` the C benchmark driver
    ``fmu_bench`` is built too and left next to the FMU. Raises :class:`FmuError` with
    CMake's output if the build fails.
    """
    src = Path(source) if source is not None else source_dir()
    if src is None or not (src / "CMakeLists.txt").is_file():
        raise FmuError("the FMU's C sources are not available (no fmu/CMakeLists.txt)")
    out = Path(out_dir) if out_dir is not None else cache_dir()
    out.mkdir(parents=True, exist_ok=True)
    cmake = _cmake()
    key = source_key(src, build_type)  # of the files as they are when the build starts
    with tempfile.TemporaryDirectory(prefix="pendhil-fmu-build-", dir=out) as tmp:
        configure = [cmake, "-S", str(src), "-B", tmp, f"-DCMAKE_BUILD_TYPE={build_type}",
                     f"-DPENDHIL_FMU_BENCH={'ON' if bench else 'OFF'}"]
        for cmd in (configure, [cmake, "--build", tmp, "--config", build_type]):
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if verbose:
                sys.stderr.write(proc.stdout + proc.stderr)
            if proc.returncode != 0:
                raise FmuError(f"FMU build failed ({' '.join(cmd)}):\n"
                               f"{proc.stdout[-4000:]}{proc.stderr[-4000:]}")
        if not (Path(tmp) / FMU_NAME).is_file():
            raise FmuError(f"FMU build produced no {FMU_NAME} in {tmp}")
        for rel in _BUILT:  # each replaced atomically, then its key; a stale one removed
            built, dest = Path(tmp) / rel, out / rel
            if built.is_file():
                dest.parent.mkdir(exist_ok=True)
                staging = dest.with_name(dest.name + ".tmp")
                shutil.copyfile(built, staging)
                os.replace(staging, dest)
                _write_key(dest, key, build_type, src)
            else:
                for old in (dest, _key_path(dest)):
                    old.unlink(missing_ok=True)
        if bench:
            driver = Path(tmp) / "fmu_bench"
            if driver.is_file():
                shutil.copy2(driver, out / "fmu_bench")
    return out / FMU_NAME


def clean() -> list[Path]:
    """Remove what :func:`build` wrote to :func:`cache_dir`; returns the removed paths."""
    removed = []
    for rel in _BUILT:
        path = cache_dir() / rel
        if path.is_file():
            path.unlink()
            removed.append(path)
        _key_path(path).unlink(missing_ok=True)
    bench = cache_dir() / "fmu_bench"
    if bench.is_file():
        bench.unlink()
        removed.append(bench)
    return removed
