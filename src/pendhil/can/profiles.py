"""Bus profiles (``drivers/profiles/*.toml``): which python-can interface, channel and bit
rate, and whether the rig is the in-process VirtualRig or a real node on the wire.

A profile file holds ``name``, ``interface`` (a python-can interface name), ``channel``,
``bitrate`` (bit/s, > 0), ``rig`` (``"virtual"`` or ``"external"``), ``key_file`` (the
file of the AES-128 key that authenticates the valve commands, relative to the profile's
directory; :mod:`pendhil.can.secoc` — the shipped simulated profiles name the published
test key, the adapter profiles name none: a real rig's key is the user's) and an optional
``[options]`` table passed to ``can.Bus`` unchanged.

Where a run's bus comes from (:func:`resolve_profile`; the command line's
``--profile/--interface/--channel/--bitrate``, :func:`add_bus_arguments`), each step
overriding the one before:

1. the shipped ``virtual`` profile (the default: nothing leaves the process);
2. ``--profile NAME|FILE``: a shipped profile or a .toml file — or ``--profile python-can``
   (``python-can:SECTION``): python-can's own configuration, :func:`can.util.load_config`,
   which reads ``can.rc``, then ``CAN_INTERFACE``/``CAN_CHANNEL``/``CAN_BITRATE``, then the
   ``[default]`` (or ``[SECTION]``) section of ``~/can.conf``, ``/etc/can.conf``,
   ``~/.can``, ``~/.canrc``; its other keys become the profile's ``options``;
3. ``--interface``, ``--channel``, ``--bitrate``: each replaces that one value.

python-can's configuration is never used unless asked for: a ``~/.canrc`` written for
another tool must not send a real rig valve commands. A profile whose interface is not
``virtual`` drives an external rig (``rig = "external"``) unless its file says otherwise.
"""

from __future__ import annotations

import argparse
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
    #: the key file of the authenticated commands (absolute, or None: none named)
    key_file: Path | None = None

    def key(self) -> bytes:
        """The AES-128 key of the authenticated commands, from :attr:`key_file`. Raises
        :class:`~pendhil.can.secoc.KeyFileError` when none is named, the file is bad, or
        it is the published test key on a bus that can reach hardware."""
        from .secoc import KeyFileError, check_key_use, load_key

        if self.key_file is None:
            raise KeyFileError(
                f"bus profile {self.name!r} names no key_file: the valve commands are "
                "authenticated (AES-CMAC, drivers/README.md); put the rig's 16-byte key as "
                "32 hex digits in a file only you can read and give it as key_file in the "
                "profile or with --key-file PATH")
        key = load_key(self.key_file)
        check_key_use(key, self.interface, self.channel, f"bus profile {self.name!r}")
        return key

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
        # python-can's slcan module warns on import when pyserial is missing, then the
        # bus fails with "The serial module is not installed": one error says it, with
        # the extra to install
        no_serial = _DropMessage("You won't be able to use the slcan can backend")
        slcan_log = logging.getLogger("can.interfaces.slcan")
        slcan_log.addFilter(no_serial)
        try:
            return can.Bus(interface=self.interface, channel=chan, **kwargs)
        except TypeError as exc:  # the interface needs (or refuses) keyword arguments
            raise ProfileError(
                f"cannot open bus {self.interface}:{chan} of profile {self.name!r}: the "
                f"interface's arguments do not fit ({exc}); give them in the profile's "
                "[options] table or with --bus-kwargs KEY=VALUE,... (e.g. socketcand needs "
                "host=127.0.0.1,port=29536)") from None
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
            if self.interface == "slcan" and "serial" in why:
                why += ' (pyserial: pip install "pendhil[slcan]")'
            raise ProfileError(f"cannot open bus {self.interface}:{chan} of profile "
                               f"{self.name!r}: {why}") from exc
        finally:
            pcan_log.removeFilter(quiet)
            slcan_log.removeFilter(no_serial)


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
    known = {"name", "interface", "channel", "bitrate", "rig", "options", "key_file"}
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
    key_file = data.get("key_file")
    if key_file is not None and not isinstance(key_file, str):
        raise ProfileError(f"{p}: key_file must be a path (a string), got {key_file!r}")
    return BusProfile(str(data.get("name", p.stem)), str(data["interface"]),
                      str(data["channel"]), bitrate, rig, options, p,
                      None if key_file is None else (p.parent / key_file).resolve())


#: ``--profile`` value that selects python-can's own configuration
PYTHON_CAN = "python-can"
DEFAULT_PROFILE = "virtual"
_NOT_PASSED = ("interface", "channel", "bitrate", "bustype")


def python_can_profile(section: str | None = None,
                       path: str | Path | None = None) -> BusProfile:
    """python-can's configuration (:func:`can.util.load_config`, ``section`` the config
    files' section, default ``[default]``) as a profile. Raises :class:`ProfileError` when it
    names no interface, an unknown one, or ``udp_multicast``."""
    from can.util import load_config

    try:
        cfg = dict(load_config(path=path, context=section))
    except (can.CanInterfaceNotImplementedError, ValueError) as exc:
        where = f"section [{section}]" if section else "the [default] section"
        raise ProfileError(
            f"python-can's configuration names no usable interface ({exc}): set "
            f"CAN_INTERFACE/CAN_CHANNEL/CAN_BITRATE or {where} of ~/.canrc") from None
    interface = str(cfg["interface"])
    bitrate = cfg.get("bitrate") or 1_000_000
    channel = cfg.get("channel")
    options = {k: v for k, v in cfg.items() if k not in _NOT_PASSED and v is not None}
    return _checked(BusProfile(PYTHON_CAN if section is None else f"{PYTHON_CAN}:{section}",
                               interface, str(channel if channel is not None else "pendhil"),
                               bitrate, "virtual" if interface == "virtual" else "external",
                               options, None), "python-can's configuration")


def resolve_profile(profile: str | Path | None = None, *, interface: str | None = None,
                    channel: str | None = None, bitrate: int | None = None,
                    key_file: str | Path | None = None,
                    bus_kwargs: dict[str, Any] | None = None) -> BusProfile:
    """The bus of a run, by the precedence in the module doc: ``profile`` (a shipped name,
    a .toml file, ``"python-can"`` or ``"python-can:SECTION"``; default ``virtual``), then
    each of ``interface``/``channel``/``bitrate`` that is not None replaces its value (a
    changed interface also sets ``rig``: ``virtual`` for python-can's virtual bus, else
    ``external``); ``key_file`` replaces the profile's key file, ``bus_kwargs`` are added
    to its ``options``. Raises :class:`ProfileError`."""
    name = str(profile) if profile is not None else DEFAULT_PROFILE
    if name == PYTHON_CAN or name.startswith(PYTHON_CAN + ":"):
        base = python_can_profile(name.partition(":")[2] or None)
    else:
        base = load_profile(name)
    if key_file is not None or bus_kwargs:
        import dataclasses

        base = dataclasses.replace(
            base, key_file=Path(key_file).resolve() if key_file is not None else base.key_file,
            options={**base.options, **(bus_kwargs or {})})
    if interface is None and channel is None and bitrate is None:
        return base
    rig = base.rig
    if interface is not None and interface != base.interface:
        rig = "virtual" if interface == "virtual" else "external"
    return _checked(BusProfile(base.name, interface or base.interface,
                               channel if channel is not None else base.channel,
                               bitrate if bitrate is not None else base.bitrate, rig,
                               dict(base.options), base.path, base.key_file),
                    "the command line")


def _checked(p: BusProfile, where: str) -> BusProfile:
    if p.interface == "udp_multicast":
        raise ProfileError(f"{where}: udp_multicast is not allowed (traffic must stay local)")
    if not isinstance(p.bitrate, int) or isinstance(p.bitrate, bool) or p.bitrate <= 0:
        raise ProfileError(f"{where}: bitrate must be a positive integer (bit/s), got "
                           f"{p.bitrate!r}")
    return p


def profile_help(default: str = DEFAULT_PROFILE) -> str:
    """The ``--profile`` help text: every shipped profile with its interface, and
    python-can's configuration; ``default`` the command's own."""
    shipped = []
    for name in available_profiles():
        try:
            p = load_profile(name)
            shipped.append(f"{name} ({p.interface}:{p.channel})")
        except ProfileError:
            shipped.append(name)
    return (f"bus profile: one shipped in drivers/profiles — {', '.join(shipped)} — or a "
            f".toml file, or '{PYTHON_CAN}[:SECTION]' for python-can's own configuration "
            "(can.rc, CAN_INTERFACE/CAN_CHANNEL/CAN_BITRATE, ~/.canrc); default "
            f"{default}")


def add_bus_arguments(parser: argparse.ArgumentParser, *,
                      default: str = DEFAULT_PROFILE, key_help: str = "") -> None:
    """The bus options every command that opens a bus takes (drivers/README.md):
    ``--profile`` (``default``: the command's), ``--interface``, ``--channel``,
    ``--bitrate``, ``--key-file`` (``key_help``: what the key authenticates),
    ``--bus-kwargs`` and ``--can-log``; read them back with :func:`profile_from_args`
    (``--can-log``: ``args.can_log``)."""
    parser.add_argument("--profile", default=default, metavar="NAME|FILE|python-can",
                        help=profile_help(default))
    parser.add_argument("--interface", default=None, metavar="NAME",
                        help="python-can interface, replacing the profile's (e.g. "
                        "virtual, socketcan, pcan, slcan)")
    parser.add_argument("--channel", default=None, metavar="CHANNEL",
                        help="bus channel, replacing the profile's (e.g. vcan0, "
                        "PCAN_USBBUS1, /dev/ttyACM0)")
    parser.add_argument("--bitrate", default=None, type=int, metavar="BIT/S",
                        help="bit rate in bit/s, replacing the profile's")
    parser.add_argument("--key-file", default=None, metavar="PATH",
                        help=f"the AES-128 key (32 hex digits) {key_help or 'of the bus'}, "
                             "replacing the profile's key_file")
    parser.add_argument("--bus-kwargs", default=None, metavar="KEY=VALUE,...",
                        help="further keyword arguments of can.Bus, added to the profile's "
                             "[options] (e.g. host=127.0.0.1,port=29536 for socketcand)")
    parser.add_argument("--can-log", default=None, metavar="PATH",
                        help="also write every frame to PATH in the format its suffix "
                             "names (.log candump, .asc, .blf, .csv: python-can's writers), "
                             "beside the MCAP session")


def profile_from_args(args: argparse.Namespace) -> BusProfile:
    """The profile the options of :func:`add_bus_arguments` select."""
    kwargs = getattr(args, "bus_kwargs", None)
    return resolve_profile(args.profile, interface=args.interface, channel=args.channel,
                           bitrate=args.bitrate, key_file=getattr(args, "key_file", None),
                           bus_kwargs=(parse_bus_kwargs(kwargs) if isinstance(kwargs, str)
                                       else kwargs))


def parse_bus_kwargs(text: str) -> dict[str, Any]:
    """``KEY=VALUE,...`` (as python-can's tools take ``--bus-kwargs``) → keyword arguments
    of ``can.Bus``: a value is an int, a float, true/false, or else a string. Raises
    :class:`ProfileError` for an item without ``=`` or an empty key."""
    out: dict[str, Any] = {}
    for item in filter(None, (i.strip() for i in text.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or not key.isidentifier():
            raise ProfileError(f"--bus-kwargs: {item!r} is not KEY=VALUE (KEY a Python "
                               "identifier)")
        out[key] = _kwarg_value(value.strip())
    return out


def _kwarg_value(v: str) -> Any:
    if v.lower() in ("true", "false"):
        return v.lower() == "true"
    for conv in (int, float):
        try:
            return conv(v)
        except ValueError:
            pass
    return v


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
