"""The design cache (pendhil.designcache): a cached design is the computed one bit for bit,
a bad file is ignored and recomputed, ``PENDHIL_NO_CACHE=1`` switches it off, and a warm
``pendhil sim`` gives the cold run's JSON without importing scipy."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pendhil import designcache
from pendhil.control import Estimator
from pendhil.design import ackermann_design, statepi_gains
from pendhil.fmu import cache_dir
from pendhil.plant import PendulumParams, linear_model

SRC = Path(__file__).resolve().parents[1] / "src"
#: the default scenario's design (scenario/scenarios/default.toml)
POLES = np.array([-9 + 6j, -9 - 6j, -3 + 4.5j, -3 - 4.5j, -15, -15, -50])
PLANT = PendulumParams(friction="viscous", td_coupling="consistent")


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """An empty design cache of this test's own (memory emptied before and after)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv(designcache.NO_CACHE_ENV, raising=False)
    designcache.forget()
    yield designcache.directory()
    designcache.forget()


def same(a: Any, b: Any, where: str = "") -> list[str]:
    """Every place where a and b differ in type, dtype, shape or any bit of a number."""
    if type(a) is not type(b):
        return [f"{where}: {type(a).__name__} != {type(b).__name__}"]
    if isinstance(a, np.ndarray | np.generic):
        ok = a.dtype == b.dtype and np.shape(a) == np.shape(b) and \
            np.asarray(a).tobytes() == np.asarray(b).tobytes()
        return [] if ok else [f"{where}: {a!r} != {b!r}"]
    if isinstance(a, float | complex):
        return [] if np.array(a).tobytes() == np.array(b).tobytes() else [f"{where}: {a} != {b}"]
    if dataclasses.is_dataclass(a):
        return [d for f in dataclasses.fields(a)
                for d in same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")]
    if isinstance(a, dict):
        if a.keys() != b.keys():
            return [f"{where}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in same(a[k], b[k], f"{where}[{k}]")]
    if isinstance(a, tuple | list):
        if len(a) != len(b):
            return [f"{where}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in same(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def test_same_sees_one_bit() -> None:
    x = np.array([0.1, -0.0])
    assert same(x, x.copy()) == []
    assert same(x, np.array([0.1, 0.0]))  # -0.0 is not 0.0 here
    assert same(x, np.array([np.nextafter(0.1, 1.0), -0.0]))
    assert same(1.0, np.float64(1.0))


def _estimator(e: Estimator) -> dict[str, Any]:
    """What an estimator multiplies with and what it reports."""
    return {"Ad": e.Ad, "Bd": e.Bd, "C": e.C, "M": e.M, "Q": e.Q, "R": e.R,
            "error_poles": e.error_poles, "phi": e.phi_rows, "gamma": e.gamma,
            "m": e.m_rows, "ad": e.ad_rows, "bd": e.bd, "c_pinv": e.c_pinv_rows}


DESIGNS = {
    "statepi": lambda: statepi_gains(*linear_model(PLANT)[:2], POLES, member="integrate:0",
                                     ts=1e-3),
    "statepi-paper-continuous": lambda: statepi_gains(*linear_model(PLANT)[:2], POLES),
    "ackermann": lambda: ackermann_design(*linear_model(PLANT)[:2], POLES[:6], ts=1e-3),
    "kalman": lambda: _estimator(Estimator.kalman(PLANT, 1e-3, force_noise=5.0,
                                                  torque_noise=0.003)),
    "luenberger": lambda: _estimator(Estimator.luenberger(PLANT, 1e-3)),
}


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_a_cached_design_is_the_computed_one_bit_for_bit(
        name: str, cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with monkeypatch.context() as m:
        m.setenv(designcache.NO_CACHE_ENV, "1")
        computed = DESIGNS[name]()  # as computed, the cache off
    assert not cache.exists()  # switched off: nothing written
    cold = DESIGNS[name]()  # computed, stored, read back from its encoding
    assert len(list(cache.iterdir())) == 1
    designcache.forget()
    warm = DESIGNS[name]()  # from the file
    again = DESIGNS[name]()  # from memory
    for got in (cold, warm, again):
        assert same(computed, got) == []


def test_every_kind_of_value_comes_back_exactly() -> None:
    @dataclasses.dataclass(frozen=True)
    class Inner:
        z: complex
        flag: bool

    value = {"f": -0.0, "nan": float("nan"), "inf": -np.inf, "i": 2**70, "s": "π", "n": None,
             "b": True, "c": 1e-300 - 2.5j, "np": np.float64(0.1), "npb": np.bool_(False),
             "npi": np.int64(-3), "fortran": np.asfortranarray(np.arange(6.0).reshape(2, 3)),
             "view": np.arange(12.0).reshape(3, 4)[:, 1:3], "cplx": np.array([1 + 2j]),
             "empty": np.zeros((0, 3)), "tuple": (1, (2.5, [3])), "dc": Inner(3j, False)}
    got = designcache.decode(*designcache.encode(value), types=(Inner,))
    assert same(value, got) == []
    assert got["fortran"].flags.f_contiguous and not got["fortran"].flags.c_contiguous
    assert got["view"].flags.writeable
    with pytest.raises(TypeError, match="cannot cache"):
        designcache.encode({"o": object()})
    with pytest.raises(TypeError, match="cannot cache"):
        designcache.encode(np.array(["text"]))


def _one_file(cache: Path) -> Path:
    (file,) = cache.iterdir()
    return file


@pytest.mark.parametrize("damage", ["garbage", "truncated", "flipped", "empty", "magic"])
def test_a_corrupt_file_is_ignored_and_replaced(damage: str, cache: Path) -> None:
    good = DESIGNS["statepi"]()
    file = _one_file(cache)
    data = file.read_bytes()
    bad = {"garbage": b"{not a design", "truncated": data[:-9], "empty": b"",
           "flipped": data[:-1] + bytes([data[-1] ^ 1]),  # one bit of the payload
           "magic": b"PENDHIL-DESIGN-CACHE 0\n" + data[len(designcache.MAGIC):]}[damage]
    file.write_bytes(bad)
    designcache.forget()
    assert same(good, DESIGNS["statepi"]()) == []
    assert file.read_bytes() == data  # recomputed and written again


def test_a_foreign_file_is_ignored(cache: Path) -> None:
    """A whole, valid file of another design under this design's name (copied, or a
    collision of names) is not taken."""
    DESIGNS["ackermann"]()
    other = _one_file(cache)
    good = DESIGNS["statepi"]()
    mine = next(f for f in cache.iterdir() if f != other)
    mine.write_bytes(other.read_bytes())
    designcache.forget()
    assert same(good, DESIGNS["statepi"]()) == []
    assert mine.read_bytes() != other.read_bytes()


def test_the_key_follows_inputs_code_and_kind(tmp_path: Path) -> None:
    code = tmp_path / "code"
    code.mkdir()
    (code / "a.py").write_text("x = 1\n")
    base = designcache.key("statepi", {"ts": 1e-3}, [code])
    assert designcache.key("statepi", {"ts": 1e-3}, [code]) == base
    assert designcache.key("statepi", {"ts": np.nextafter(1e-3, 1.0)}, [code]) != base
    assert designcache.key("ackermann", {"ts": 1e-3}, [code]) != base
    copy, other = tmp_path / "copy", tmp_path / "other"
    for folder, text in ((copy, "x = 1\n"), (other, "x = 2\n")):
        folder.mkdir()
        (folder / "a.py").write_text(text)
    assert designcache.key("statepi", {"ts": 1e-3}, [copy]) == base  # the source, not where
    assert designcache.key("statepi", {"ts": 1e-3}, [other]) != base


def test_the_key_follows_the_kernel_choice() -> None:
    """A variable that picks other BLAS or SIMD kernels (other last bits) is another key."""
    code = "from pendhil import designcache; print(designcache.key('k', {'x': 1.0}, []))"

    def key(**env: str) -> str:
        e = {k: v for k, v in os.environ.items() if k not in designcache.KERNEL_ENV}
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, env={**e, "PYTHONPATH": str(SRC), **env}
                              ).stdout.strip()

    plain = key()
    assert len(plain) == 64 and key() == plain
    assert key(OPENBLAS_CORETYPE="Prescott") != plain
    assert key(NPY_DISABLE_CPU_FEATURES="AVX512F") != plain


def test_a_design_that_warns_is_not_stored(cache: Path) -> None:
    def noisy() -> dict[str, Any]:
        warnings.warn("ill-conditioned", RuntimeWarning, stacklevel=1)
        return {"K": np.ones(2)}

    for _ in range(2):  # the warning every time: nothing stored
        with pytest.warns(RuntimeWarning, match="ill-conditioned"):
            got = designcache.cached("noisy", {}, noisy, code=[])
        assert same(got, {"K": np.ones(2)}) == []
    assert not cache.exists() or not list(cache.iterdir())


def test_what_cannot_be_encoded_is_computed_and_not_stored(cache: Path) -> None:
    box = object()
    assert designcache.cached("odd", {"x": box}, lambda: 1.5, code=[]) == 1.5  # inputs
    assert designcache.cached("odd", {}, lambda: box, code=[]) is box  # result
    assert not cache.exists() or not list(cache.iterdir())


def test_errors_are_not_stored(cache: Path) -> None:
    def fails() -> Any:
        raise ValueError("no design")

    with pytest.raises(ValueError, match="no design"):
        designcache.cached("fails", {}, fails, code=[])
    assert not cache.exists() or not list(cache.iterdir())


def test_prune_keeps_the_newest(tmp_path: Path) -> None:
    for i in range(10):
        f = tmp_path / f"x-{i}.bin"
        f.write_bytes(b"")
        os.utime(f, ns=(i * 10**9, i * 10**9))
    assert designcache.prune(tmp_path, keep=10) == 0
    (tmp_path / "x-10.bin").write_bytes(b"")
    assert designcache.prune(tmp_path, keep=10) == 6
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "x-10.bin", "x-6.bin", "x-7.bin", "x-8.bin", "x-9.bin"]


# ---- the CLI: cold and warm runs -------------------------------------------------------
def _cache_without_designs(tmp_path: Path) -> Path:
    """An XDG_CACHE_HOME holding links to this checkout's built FMUs, native loop and wire
    snapshot (so nothing is rebuilt) but no designs."""
    home = tmp_path / "xdg"
    mine = home / cache_dir().relative_to(cache_dir().parents[1])
    mine.mkdir(parents=True)
    if cache_dir().is_dir():
        for entry in cache_dir().iterdir():
            if entry.name != "designs":
                (mine / entry.name).symlink_to(entry)
    return home


_SIM = ("import sys\n"
        "from pendhil.cli import main\n"
        "rc = main(['sim', '--json', '--no-log', '--no-plot'])\n"
        "print(json.dumps([m in sys.modules for m in ('scipy', 'tqdm')]), file=sys.stderr)\n")


def _sim(home: Path, **env: str) -> tuple[Any, list[bool]]:
    """(the JSON of `pendhil sim --json --no-log --no-plot`, whether it imported scipy,
    whether tqdm — off a terminal there is no progress bar to show)."""
    run_env = {**os.environ, "PYTHONPATH": str(SRC), "XDG_CACHE_HOME": str(home)}
    run_env.pop(designcache.NO_CACHE_ENV, None)
    run_env.update(env)
    p = subprocess.run([sys.executable, "-c", "import json\n" + _SIM], env=run_env,
                       capture_output=True, text=True, timeout=300, check=True)
    return json.loads(p.stdout), json.loads(p.stderr.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_warm_sim_gives_the_cold_runs_json_without_scipy_or_tqdm(tmp_path: Path) -> None:
    home = _cache_without_designs(tmp_path)
    designs = home / cache_dir().relative_to(cache_dir().parents[1]) / "designs"
    off, off_scipy = _sim(home, **{designcache.NO_CACHE_ENV: "1"})
    assert not designs.exists()
    cold, cold_scipy = _sim(home)
    assert sorted(p.name.split("-")[0] for p in designs.iterdir()) == ["kalman", "statepi"]
    warm, warm_scipy = _sim(home)
    assert (off_scipy, cold_scipy, warm_scipy) == ([True, False], [True, False],
                                                   [False, False])
    assert off == cold == warm
    assert off["runs"][0]["status"] == "ok"
