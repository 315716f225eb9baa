"""Bus profiles (``drivers/profiles/*.toml``): which python-can interface, channel and bit
rate, and whether the rig is the in-process VirtualRig or a real node on the wire.

A profile file holds ``name``, ``interface`` (a python-can interface name), ``channel``,
``bitrate`` (bit/s, > 0), ``rig`` (``"virtual"`` or ``"external"``) and an optional
``[options]`` table passed to ``can.Bus`` unchanged.
"""

from __future__ import annotations

import logging
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from ..errors import PendhilError
from .contract import drivers_dir


class ProfileError(PendhilError):
    """A bus profile is missing, unreadable or has a bad value."""


@dataclass(frozen=True)
class BusProfile:
    """One bus configuration (see the module doc)."""

    name: str
    interface: str
    channel: str
    bitrate: int
    rig: str = "virtual"
    options: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    def open(self, channel: str | None = None) -> can.BusABC:
        """A new bus on this profile (``channel`` overrides, e.g. a per-session virtual
        channel). Raises :class:`ProfileError` naming the interface when it fails."""
        kwargs = dict(self.options)
        if self.interface != "virtual":
            kwargs.setdefault("bitrate", self.bitrate)
        chan = channel or self.channel
        # python-can's PCAN module warns on import that it has no ``uptime`` library (its
        # timestamps are then relative to boot): nothing to act on here — the listener
        # only uses a bus timestamp that is within 1 s of the wall clock
        quiet = _DropMessage("uptime library not available")
        pcan_log = logging.getLogger("can.pcan")
        if self.interface == "pcan":
            pcan_log.addFilter(quiet)
        try:
            return can.Bus(interface=self.interface, channel=chan, **kwargs)
        except (can.CanError, OSError, ImportError, ValueError) as exc:
            why = str(exc)
            if self.interface == "socketcan":
                reason = socketcan_unavailable(chan)
                if reason is not None:
                    why = reason
                    if not reason.startswith("no "):  # no SocketCAN at all on this host
                        why += (f"; {chan} needs a Linux host whose kernel has SocketCAN "
                                "and the vcan module, where `sudo drivers/setup-vcan.sh` "
                                "creates it (--profile virtual runs the same loop on "
                                "python-can's in-process bus)")
            if self.interface == "remote":
                why += _remote_hint(chan, exc)
            raise ProfileError(f"cannot open bus {self.interface}:{chan} of profile "
                               f"{self.name!r}: {why}") from exc
        finally:
            pcan_log.removeFilter(quiet)


def _remote_hint(channel: str, exc: Exception) -> str:
    """What to do when a python-can-remote bus (``interface = "remote"``) cannot open:
    install the plugin, or start its server on the channel's loopback port."""
    if isinstance(exc, can.CanInterfaceNotImplementedError):
        return ('; the remote interface is the python-can-remote plugin: '
                'pip install "pendhil[remote]"')
    port = channel.rstrip("/").rsplit(":", 1)[-1]
    return ("; is its server running? start it first: python -m can_remote --interface "
            f"virtual --channel pendhil --host 127.0.0.1 --port {port}")


class _DropMessage(logging.Filter):
    """Drops the log records whose message starts with ``prefix``."""

    def __init__(self, prefix: str) -> None:
        super().__init__()
        self.prefix = prefix

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(self.prefix)


def available_profiles() -> list[str]:
    """Names of the profiles shipped in ``drivers/profiles``."""
    return sorted(p.stem for p in (drivers_dir() / "profiles").glob("*.toml"))


def load_profile(name_or_path: str | Path) -> BusProfile:
    """The profile named ``name_or_path`` (a shipped one) or read from that file."""
    p = Path(name_or_path)
    if not (p.suffix == ".toml" or p.is_file()):
        p = drivers_dir() / "profiles" / f"{name_or_path}.toml"
    if not p.is_file():
        raise ProfileError(f"no bus profile {str(name_or_path)!r}; shipped: "
                           f"{', '.join(available_profiles())} (or give a .toml file)")
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ProfileError(f"cannot read bus profile {p}: {exc}") from exc
    known = {"name", "interface", "channel", "bitrate", "rig", "options"}
    unknown = set(data) - known
    if unknown:
        raise ProfileError(f"{p}: unknown key(s) {', '.join(sorted(unknown))}; "
                           f"expected {', '.join(sorted(known))}")
    for key in ("interface", "channel", "bitrate"):
        if key not in data:
            raise ProfileError(f"{p}: missing {key!r}")
    if data["interface"] == "udp_multicast":
        raise ProfileError(f"{p}: udp_multicast is not allowed (traffic must stay local)")
    bitrate = data["bitrate"]
    if not isinstance(bitrate, int) or isinstance(bitrate, bool) or bitrate <= 0:
        raise ProfileError(f"{p}: bitrate must be a positive integer (bit/s), got "
                           f"{bitrate!r}")
    rig = data.get("rig", "virtual")
    if rig not in ("virtual", "external"):
        raise ProfileError(f"{p}: rig must be 'virtual' or 'external', got {rig!r}")
    options = data.get("options", {})
    if not isinstance(options, dict):
        raise ProfileError(f"{p}: [options] must be a table")
    return BusProfile(str(data.get("name", p.stem)), str(data["interface"]),
                      str(data["channel"]), bitrate, rig, options, p)


def socketcan_unavailable(channel: str = "vcan0") -> str | None:
    """Why a SocketCAN ``channel`` cannot be used on this host, or None when it can.

    Opens and binds a raw CAN socket (no traffic is sent): a Python without AF_CAN, a
    kernel without SocketCAN, or a missing interface each get their own reason, so a test
    or a user sees what to fix (``drivers/setup-vcan.sh`` creates vcan0).
    """
    import socket

    if not hasattr(socket, "AF_CAN"):
        return "this Python has no AF_CAN"
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        return f"the kernel has no SocketCAN ({exc.strerror})"
    try:
        s.bind((channel,))
    except OSError:
        how = " (run drivers/setup-vcan.sh as root)" if channel.startswith("vcan") else ""
        return f"no {channel} interface{how}"
    finally:
        s.close()
    return None
