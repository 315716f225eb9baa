"""The simulation's wire sensor frames (pendhil.scenario.wire): the DBC parsed by cantools
once per file version, then rebuilt from a snapshot without importing cantools."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from pendhil.can.contract import dbc_path, load_contract, wire_resolution
from pendhil.scenario import wire

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    wire._frames.cache_clear()
    yield tmp_path / "cache"
    wire._frames.cache_clear()


def _plans(codec: object) -> tuple[object, ...]:
    return codec.signals  # type: ignore[attr-defined,no-any-return]


def test_snapshot_gives_the_contracts_codecs(cache: Path) -> None:
    c = load_contract()
    first = wire.wire_frames()  # parsed with cantools, snapshot written
    assert list(cache.rglob("*.json"))
    wire._frames.cache_clear()
    again = wire.wire_frames()  # rebuilt from the snapshot
    for f in (first, again):
        assert _plans(f.encoder) == _plans(c.encoder)
        assert _plans(f.pressure) == _plans(c.pressure)
        assert f.pressure.data_ids == c.pressure.data_ids
        assert f.encoder.cycle_time == c.encoder.cycle_time
    assert wire.wire_resolution(1.8e-4) == wire_resolution(1.8e-4, c)
    for v in (-1.0, -0.123456, 0.0, 3.3e-6, 0.5):
        assert again.encoder.to_raw("Position", v) == c.encoder.to_raw("Position", v)


def test_an_edited_dbc_is_parsed_again(cache: Path, tmp_path: Path) -> None:
    dbc = tmp_path / "edited.dbc"
    text = dbc_path().read_text(encoding="utf-8")
    dbc.write_text(text, encoding="utf-8")
    assert wire.wire_frames(dbc).encoder.signals[
        wire.wire_frames(dbc).encoder.index["Position"]].scale == 1e-5
    edited = text.replace("SG_ Position : 16|16@1- (1e-05,0) [-0.32768|0.32767]",
                          "SG_ Position : 16|16@1- (2e-05,0) [-0.65536|0.65534]")
    assert edited != text
    dbc.write_text(edited, encoding="utf-8")
    st = dbc.stat()
    os.utime(dbc, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # a later mtime, surely
    e = wire.wire_frames(dbc).encoder
    assert e.signals[e.index["Position"]].scale == 2e-5


def test_a_corrupt_snapshot_is_ignored(cache: Path) -> None:
    wire.wire_frames()
    for f in cache.rglob("*.json"):
        f.write_text("{not json", encoding="utf-8")
    wire._frames.cache_clear()
    assert wire.wire_resolution(1.8e-4) == wire_resolution(1.8e-4)


def test_a_warm_default_run_build_imports_neither_cantools_nor_python_can(cache: Path) -> None:
    code = ("import sys\n"
            "from pendhil.scenario import load_scenario, build_runs\n"
            "from pendhil.cosim.rig import WireSensors\n"
            "sc = load_scenario('default')\n"
            "b = build_runs(sc)\n"
            "WireSensors(sc.runs[0].plant)\n"
            "print(int('cantools' in sys.modules), int('can' in sys.modules))\n")
    env = {**os.environ, "PYTHONPATH": str(SRC), "XDG_CACHE_HOME": str(cache)}
    cold = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True).stdout.split()
    warm = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True).stdout.split()
    assert cold == ["1", "1"]  # the first run parses the DBC (cantools imports python-can)
    assert warm == ["0", "0"]
