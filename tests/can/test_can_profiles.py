"""Bus profiles that cannot open say why in words, and drivers/setup-vcan.sh says what it
did. Both run against this host as it is (no SocketCAN here: the vcan test is skipped
where the kernel has it)."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pendhil import cli
from pendhil.can.profiles import socketcan_unavailable

SETUP_VCAN = Path(__file__).parents[2] / "drivers" / "setup-vcan.sh"


def test_vcan_profile_on_a_kernel_without_socketcan_says_so(capsys):
    reason = socketcan_unavailable()
    if reason is None or not reason.startswith("the kernel has no SocketCAN"):
        pytest.skip(f"this host's kernel has SocketCAN ({reason or 'vcan0 is up'})")
    rc = cli.main(["hil", "--profile", "vcan0", "--lockstep", "--duration", "0.1",
                   "--no-log"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "the kernel has no SocketCAN" in err and "setup-vcan.sh" in err, err
    assert "vcan module" in err and "--profile virtual" in err, err
    assert "[Errno" not in err  # the bare errno text is not the message


def test_pcan_profile_does_not_print_pythoncans_uptime_warning():
    # python-can's PCAN module logs "uptime library not available …" when it is imported
    # (once per process: a fresh interpreter); the error itself is the one line left
    if importlib.util.find_spec("uptime") is not None:
        pytest.skip("the uptime library is installed: python-can has nothing to warn about")
    code = ("from pendhil.can.profiles import load_profile, ProfileError\n"
            "try:\n    load_profile('pcan-usb').open()\n"
            "except ProfileError as exc:\n    print(exc)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert "cannot open bus pcan:" in proc.stdout, (proc.stdout, proc.stderr)
    assert "uptime" not in proc.stderr, proc.stderr


def _setup_vcan(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["/bin/bash", str(SETUP_VCAN), *args], capture_output=True,
                          text=True, timeout=30, env=env)


def test_setup_vcan_down_without_the_interface_says_there_was_none():
    if shutil.which("ip") is None:
        pytest.skip("no ip command on this host")
    iface = "pdhnone0"  # an interface that does not exist: nothing is touched
    assert subprocess.run(["ip", "link", "show", iface], capture_output=True).returncode
    proc = _setup_vcan("--down", env={**os.environ, "IFACE": iface})
    assert proc.returncode == 0, proc.stderr
    assert "removed" not in proc.stdout
    assert f"no {iface}" in proc.stdout and "nothing to remove" in proc.stdout


def test_setup_vcan_without_lsmod_or_vcan_module_fails_cleanly(tmp_path):
    # PATH with only ip (no modprobe, no lsmod, no grep): the module check must not call
    # a missing command; on a host without the vcan module it fails with its own message
    ip = shutil.which("ip")
    if ip is None:
        pytest.skip("no ip command on this host")
    if Path("/sys/module/vcan").exists():
        pytest.skip("the vcan module is loaded here: the script would create an interface")
    (tmp_path / "ip").symlink_to(ip)
    proc = _setup_vcan(env={"PATH": str(tmp_path), "IFACE": "pdhtest0"})
    assert proc.returncode == 1
    assert "command not found" not in proc.stderr, proc.stderr
    assert "cannot load the vcan kernel module" in proc.stderr
