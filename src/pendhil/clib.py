"""pendhil's C library, ``libpendhil_loop`` (``native/``): where it is, how it is built,
loaded once. The native closed loop (:mod:`pendhil.cosim.native_lib` sets its prototypes)
and the session recorder's chunk writer thread (:mod:`pendhil.log.record.chunkthread`) both
live in it.

Where it comes from (:func:`library_path`): the copy built into the cache
(``$XDG_CACHE_HOME/pendhil/<version>/native/``, rebuilt when ``native/`` in a source
checkout is newer), else the one installed with the package (``pendhil/_native/``), else
built now from the sources with CMake.
"""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .fmu import FmuError, cache_dir, installed_file

LIB_NAME = {"win32": "pendhil_loop.dll", "darwin": "libpendhil_loop.dylib"}.get(
    sys.platform, "libpendhil_loop.so")
#: the sources whose change rebuilds a source checkout's cached library
SOURCES = ("loop.c", "loop.h", "chunkwriter.c", "chunkwriter.h", "CMakeLists.txt")


class NativeLoopError(FmuError):
    """The native library cannot be found, built or loaded."""


def _repo_native() -> Path:
    return Path(__file__).resolve().parents[2] / "native"


def _source_dir() -> Path | None:
    """``native/`` of a source checkout, else the sources installed with the package."""
    repo = _repo_native()
    if (repo / "loop.c").is_file() and (repo / "CMakeLists.txt").is_file():
        return repo
    here = Path(__file__).resolve().parent / "_native" / "source"
    return here if (here / "loop.c").is_file() else None


def _packaged() -> Path | None:
    return installed_file("_native", LIB_NAME)


def _newest_source(src: Path) -> float:
    return max((f.stat().st_mtime for f in (src / name for name in SOURCES) if f.is_file()),
               default=0.0)


def build(out_dir: str | os.PathLike[str] | None = None, *, source: Path | None = None,
          floor: bool = False) -> Path:
    """Build ``libpendhil_loop`` with CMake into ``out_dir`` (default the cache's
    ``native/``), replaced atomically; ``floor`` also builds the benchmark's C driver
    ``pendhil_floor``. Raises :class:`NativeLoopError` with CMake's output on failure."""
    src = source if source is not None else _source_dir()
    if src is None:
        raise NativeLoopError("the native loop's C sources are not available (native/)")
    out = Path(out_dir) if out_dir is not None else cache_dir() / "native"
    out.mkdir(parents=True, exist_ok=True)
    cmake = shutil.which("cmake")
    if cmake is None:
        raise NativeLoopError("cmake not found on PATH: the native loop needs CMake and a C "
                              "compiler (or run with --loop python)")
    with tempfile.TemporaryDirectory(prefix="pendhil-native-build-", dir=out) as tmp:
        cmds = [[cmake, "-S", str(src), "-B", tmp, "-DCMAKE_BUILD_TYPE=Release",
                 f"-DPENDHIL_FLOOR={'ON' if floor else 'OFF'}"],
                [cmake, "--build", tmp, "--config", "Release"]]
        for cmd in cmds:
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                raise NativeLoopError(f"native loop build failed ({' '.join(cmd)}):\n"
                                      f"{proc.stdout[-4000:]}{proc.stderr[-4000:]}")
        built = next(Path(tmp).rglob(LIB_NAME), None)
        if built is None:
            raise NativeLoopError(f"the native loop build produced no {LIB_NAME}")
        staging = out / (LIB_NAME + ".tmp")
        shutil.copyfile(built, staging)
        os.replace(staging, out / LIB_NAME)
        if floor:
            driver = next(Path(tmp).rglob("pendhil_floor"), None)
            if driver is not None:
                shutil.copy2(driver, out / "pendhil_floor")
    return out / LIB_NAME


def library_path() -> Path:
    """The library in use (see the module doc); builds it when there is none, or when the
    cached one is older than a source checkout's ``native/``."""
    cached = cache_dir() / "native" / LIB_NAME
    src = _source_dir()
    repo = _repo_native()
    if cached.is_file() and not (src == repo and _newest_source(repo) > cached.stat().st_mtime):
        return cached
    packaged = _packaged()
    if packaged is not None and src != repo:
        return packaged
    return build()


@functools.cache
def load() -> ctypes.CDLL:
    """The library (:func:`library_path`), loaded once; raises :class:`NativeLoopError`."""
    path = library_path()
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:
        raise NativeLoopError(f"cannot load the native loop {path}: {exc}") from None
