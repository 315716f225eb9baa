"""Where the plant FMU ``PneumaticPendulum.fmu`` is, and how to (re)build it from source.

The same build also gives the controller FMU template ``StatePIController.fmu`` (zero
gains; ``pendhil export controller`` writes a designed copy): :func:`controller_template`
finds it by steps 2–4 below.

Resolution order of :func:`fmu_path` (the first that applies wins):

1. ``$PENDHIL_FMU`` — an explicit path; it must name an existing file.
2. The FMU written by :func:`build` (``pendhil fmu build``):
   ``$XDG_CACHE_HOME/pendhil/<version>/PneumaticPendulum.fmu``
   (``~/.cache/pendhil/<version>/…`` when ``XDG_CACHE_HOME`` is unset).
3. The FMU installed with the package by ``pip install`` (``pendhil/_fmu/``).
4. None of these: the FMU is built once from the sources into the cache of step 2.

So after editing the C sources, ``pendhil fmu build`` makes the new FMU the one in use;
``pendhil fmu clean`` removes it again so that the installed one is used. In a source
checkout (editable install), step 3 warns with :class:`StaleFmuWarning` when the
installed FMU is older than the C sources.
"""

from __future__ import annotations

import importlib.resources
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
MODEL_IDENTIFIER = "PneumaticPendulum"
CONTROLLER_FMU_NAME = "StatePIController.fmu"
#: the FMI 3.0 twins of both FMUs (the same model.c, the FMI 3.0 glue): in the
#: ``fmi3/`` folder of the cache and of the installed ``_fmu/``
FMI3_DIR = "fmi3"


class FmuError(PendhilError):
    """The plant FMU cannot be found, built or loaded, lacks a variable, or failed in a
    call during a run (the one FMU error; ``pendhil.cosim.plant`` raises it too)."""


def cache_dir() -> Path:
    """Directory that :func:`build` writes to by default (need not exist yet)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pendhil" / __version__


def packaged_fmu(name: str = FMU_NAME) -> Path | None:
    """The FMU ``name`` installed inside the package by ``pip install``, or None."""
    here = Path(__file__).resolve().parent / "_fmu" / name
    if here.is_file():
        return here
    try:  # editable installs keep CMake-installed files outside src/
        candidate = importlib.resources.files("pendhil").joinpath("_fmu", name)
        if candidate.is_file():
            return Path(str(candidate))
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError, TypeError):
        pass
    try:
        import pendhil._fmu as fmu_pkg  # namespace package of the installed data files

        for entry in getattr(fmu_pkg, "__path__", []):
            path = Path(entry) / name
            if path.is_file():
                return path
    except ImportError:
        pass
    return None


def source_dir() -> Path | None:
    """The FMU's CMake source tree: the repository's ``fmu/`` when running from a source
    checkout, else the copy installed with the package (``pendhil/_fmu/source``)."""
    repo = Path(__file__).resolve().parents[2] / "fmu"
    if (repo / "CMakeLists.txt").is_file() and (repo / "src" / "fmi2.c").is_file():
        return repo
    try:
        import pendhil._fmu as fmu_pkg

        for entry in getattr(fmu_pkg, "__path__", []):
            src = Path(entry) / "source"
            if (src / "CMakeLists.txt").is_file():
                return src
    except ImportError:
        pass
    return None


def fmu_path(*, build_if_missing: bool = True) -> Path:
    """Path of the plant FMU, by the resolution order of this module's docstring.

    Raises :class:`FmuError` if ``$PENDHIL_FMU`` names a missing file, or if no FMU exists
    and it cannot be built (``build_if_missing=False``, no sources, or no CMake).
    """
    return locate()[0]


def locate(*, build_if_missing: bool = True) -> tuple[Path, str]:
    """Like :func:`fmu_path`, also naming the step that found it:
    ``"env"``, ``"build"``, ``"package"`` or ``"built-now"``."""
    env = os.environ.get(ENV_VAR)
    if env:
        path = Path(env).expanduser()
        if not path.is_file():
            raise FmuError(f"{ENV_VAR}={env!r} does not name an existing file")
        return path.resolve(), "env"
    cached = cache_dir() / FMU_NAME
    if cached.is_file():
        return cached, "build"
    packaged = packaged_fmu()
    if packaged is not None:
        _warn_if_stale(packaged)
        return packaged, "package"
    if not build_if_missing:
        raise FmuError(
            f"no {FMU_NAME}: not installed with the package and not built; "
            "run `pendhil fmu build` (needs CMake and a C compiler)")
    print(f"pendhil: building {FMU_NAME} from source (first use) …", file=sys.stderr)
    return build(), "built-now"


def fmi3_path(name: str = FMU_NAME, *, build_if_missing: bool = True) -> tuple[Path, str]:
    """The FMI 3.0 twin of the plant (``name`` = :data:`FMU_NAME`) or of the controller
    template (:data:`CONTROLLER_FMU_NAME`) and the step that found it (``"build"``,
    ``"package"``, ``"built-now"``): the one :func:`build` wrote to
    ``cache_dir()/fmi3/``, else the installed ``_fmu/fmi3/``, else built now.

    Raises :class:`FmuError` like :func:`fmu_path` when there is none and none can be built.
    """
    if name not in (FMU_NAME, CONTROLLER_FMU_NAME):
        raise FmuError(f"no FMI 3.0 FMU {name!r} (there are {FMU_NAME}, {CONTROLLER_FMU_NAME})")
    cached = cache_dir() / FMI3_DIR / name
    if cached.is_file():
        return cached, "build"
    packaged = packaged_fmu(f"{FMI3_DIR}/{name}")
    if packaged is not None:
        _warn_if_stale(packaged)
        return packaged, "package"
    if not build_if_missing:
        raise FmuError(f"no FMI 3.0 {name}: not installed with the package and not built; "
                       "run `pendhil fmu build` (needs CMake and a C compiler)")
    print("pendhil: building the FMUs (FMI 2.0 and 3.0) from source …", file=sys.stderr)
    build()
    if not cached.is_file():
        raise FmuError(f"the FMU build produced no {FMI3_DIR}/{name}")
    return cached, "built-now"


def controller_template(*, build_if_missing: bool = True) -> Path:
    """Path of the controller FMU template ``StatePIController.fmu`` (zero gains): the one
    :func:`build` wrote to :func:`cache_dir`, else the installed one, else built now.

    Raises :class:`FmuError` like :func:`fmu_path` when there is none and none can be built.
    """
    cached = cache_dir() / CONTROLLER_FMU_NAME
    if cached.is_file():
        return cached
    packaged = packaged_fmu(CONTROLLER_FMU_NAME)
    if packaged is not None:
        _warn_if_stale(packaged)
        return packaged
    if not build_if_missing:
        raise FmuError(f"no {CONTROLLER_FMU_NAME}: not installed with the package and not "
                       "built; run `pendhil fmu build` (needs CMake and a C compiler)")
    print(f"pendhil: building {CONTROLLER_FMU_NAME} from source (first use) …", file=sys.stderr)
    build()
    if not cached.is_file():
        raise FmuError(f"the FMU build produced no {CONTROLLER_FMU_NAME}")
    return cached


class StaleFmuWarning(UserWarning):
    """The installed FMU is older than the C sources of the checkout it was built from."""


def _warn_if_stale(fmu: Path) -> None:
    """Warn (once per call site) if a source checkout's fmu/ files are newer than ``fmu``
    — an editable install whose C code changed without ``pendhil fmu build``."""
    repo = Path(__file__).resolve().parents[2] / "fmu"
    if source_dir() != repo:
        return
    files = [*repo.glob("*/modelDescription.xml"), *repo.glob("*/*.[ch]")]
    newest = max((f.stat().st_mtime for f in files if f.is_file()), default=0.0)
    if newest > fmu.stat().st_mtime:
        warnings.warn(f"{fmu} is older than the sources in {repo}: run `pendhil fmu build` "
                      "(or `pip install -e . --no-deps`) to use the current model",
                      StaleFmuWarning, stacklevel=3)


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
    build_type: str = "Release",
    bench: bool = False,
    verbose: bool = False,
) -> Path:
    """Configure and build the FMU with CMake; return the path of the new ``.fmu``.

    The FMU goes to ``out_dir`` (default :func:`cache_dir`, where :func:`fmu_path` finds
    it); it is replaced atomically, so a reader never sees half a file. ``source`` is the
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
        built = Path(tmp) / FMU_NAME
        if not built.is_file():
            raise FmuError(f"FMU build produced no {FMU_NAME} in {tmp}")
        target = out / FMU_NAME
        staging = out / (FMU_NAME + ".tmp")
        shutil.copyfile(built, staging)
        os.replace(staging, target)
        for name in (FMU_NAME, CONTROLLER_FMU_NAME):  # the FMI 3.0 twins
            twin = Path(tmp) / FMI3_DIR / name
            if twin.is_file():
                (out / FMI3_DIR).mkdir(exist_ok=True)
                staging = out / FMI3_DIR / (name + ".tmp")
                shutil.copyfile(twin, staging)
                os.replace(staging, out / FMI3_DIR / name)
        controller = Path(tmp) / CONTROLLER_FMU_NAME
        if controller.is_file():
            staging = out / (CONTROLLER_FMU_NAME + ".tmp")
            shutil.copyfile(controller, staging)
            os.replace(staging, out / CONTROLLER_FMU_NAME)
        if bench:
            driver = Path(tmp) / "fmu_bench"
            if driver.is_file():
                shutil.copy2(driver, out / "fmu_bench")
    return target


def clean() -> list[Path]:
    """Remove what :func:`build` wrote to :func:`cache_dir`; returns the removed paths."""
    removed = []
    for name in (FMU_NAME, CONTROLLER_FMU_NAME, "fmu_bench", f"{FMI3_DIR}/{FMU_NAME}",
                 f"{FMI3_DIR}/{CONTROLLER_FMU_NAME}"):
        path = cache_dir() / name
        if path.is_file():
            path.unlink()
            removed.append(path)
    return removed
