"""Bus profiles from python-can's own configuration, the command-line overrides, and the
order between them (drivers/README.md "Choosing the bus")."""

from __future__ import annotations

import argparse
import importlib.util

import can
import pytest

from pendhil.can.contract import drivers_dir
from pendhil.can.profiles import (
    ProfileError,
    add_bus_arguments,
    load_profile,
    profile_from_args,
    profile_help,
    resolve_profile,
)


@pytest.fixture
def canrc(tmp_path, monkeypatch):
    """A home directory whose ~/.canrc has a [default] and a [bench] section, and no
    CAN_* variables (python-can reads ~/.canrc through HOME)."""
    monkeypatch.setenv("HOME", str(tmp_path))
    for var in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(var, raising=False)
    (tmp_path / ".canrc").write_text(
        "[default]\ninterface = virtual\nchannel = from-canrc\nbitrate = 250000\n"
        "receive_own_messages = False\n\n"
        "[bench]\ninterface = pcan\nchannel = PCAN_USBBUS2\nbitrate = 500000\n")
    return tmp_path


def _args(*argv):
    p = argparse.ArgumentParser()
    add_bus_arguments(p)
    return p.parse_args(list(argv))


def test_canrc_sections_become_profiles(canrc):
    p = resolve_profile("python-can")
    assert (p.interface, p.channel, p.bitrate, p.rig) == ("virtual", "from-canrc", 250000,
                                                          "virtual")
    assert p.options == {"receive_own_messages": False}
    b = resolve_profile("python-can:bench")
    assert (b.interface, b.channel, b.bitrate, b.rig) == ("pcan", "PCAN_USBBUS2", 500000,
                                                          "external")


def test_environment_beats_the_file_and_options_beat_both(canrc, monkeypatch):
    monkeypatch.setenv("CAN_CHANNEL", "from-env")
    monkeypatch.setenv("CAN_BITRATE", "125000")
    p = profile_from_args(_args("--profile", "python-can"))
    assert (p.interface, p.channel, p.bitrate) == ("virtual", "from-env", 125000)
    p = profile_from_args(_args("--profile", "python-can", "--channel", "cli",
                                "--bitrate", "1000000"))
    assert (p.channel, p.bitrate) == ("cli", 1000000)


def test_python_can_configuration_is_used_only_when_asked_for(canrc):
    assert profile_from_args(_args()).name == "virtual"  # ~/.canrc does not take over
    assert profile_from_args(_args()).channel == load_profile("virtual").channel
    v = profile_from_args(_args("--profile", "vcan0", "--interface", "virtual"))
    assert (v.name, v.interface, v.channel, v.rig) == ("vcan0", "virtual", "vcan0",
                                                       "virtual")


def test_a_python_can_profile_opens_a_working_bus(canrc):
    p = resolve_profile("python-can")
    a, b = p.open(), p.open()
    try:
        a.send(can.Message(arbitration_id=0x120, data=b"\x01\x02", is_extended_id=False))
        got = b.recv(timeout=1.0)
        assert got is not None and got.arbitration_id == 0x120 and bytes(got.data) == b"\1\2"
    finally:
        a.shutdown()
        b.shutdown()


def test_bad_configurations_are_named(canrc, monkeypatch, tmp_path):
    (tmp_path / ".canrc").write_text("[default]\nchannel = x\n")
    with pytest.raises(ProfileError, match="names no usable interface.*CAN_INTERFACE"):
        resolve_profile("python-can")
    with pytest.raises(ProfileError, match="udp_multicast"):
        resolve_profile("virtual", interface="udp_multicast")
    with pytest.raises(ProfileError, match="bitrate must be a positive"):
        resolve_profile("virtual", bitrate=0)


def test_profile_help_lists_every_shipped_profile():
    text = profile_help()
    shipped = sorted(p.stem for p in (drivers_dir() / "profiles").glob("*.toml"))
    assert len(shipped) >= 5
    for name in shipped:
        assert f"{name} (" in text
    assert "python-can" in text and "~/.canrc" in text


@pytest.mark.skipif(importlib.util.find_spec("serial") is not None,
                    reason="pyserial is installed (pendhil[slcan])")
def test_slcan_without_pyserial_names_the_extra():
    with pytest.raises(ProfileError, match=r'pip install "pendhil\[slcan\]"'):
        load_profile("slcan").open()
