"""Authenticated valve commands, the way vehicles do it (AUTOSAR SecOC).

E2E (CRC-8 + alive counter, :mod:`pendhil.can.e2e`) catches corruption; any node on the
bus can compute it from the public DBC, so it proves nothing about *who* sent a frame.
Every ``ValveCmd`` therefore carries a truncated MAC, and the rig obeys only frames whose
MAC verifies under the key and a freshness value newer than any it accepted:

* **MAC** (``ValveCmd.Mac``, bytes 4–7): the first 4 bytes of AES-128-CMAC (RFC 4493,
  `cryptography`) over ``DataId || authentic payload || FreshnessValue`` — DataId = the
  frame ID as 2 bytes big-endian, the authentic payload = bytes 1–3 (Counter, Enable,
  FaultReset, Voltage), FreshnessValue = 8 bytes big-endian. The E2E CRC (byte 0) is
  computed last, over bytes 1–7 with the MAC: the rig checks the cheap CRC first, so a
  corrupted frame never costs a CMAC.
* **Freshness value** = ``Epoch << 32 | M``: ``M`` is the sender's 32-bit message counter,
  +1 per frame; its low 4 bits are the E2E ``Counter`` (the truncated freshness value on
  the wire — SecOCFreshnessValueTruncLength = 4). The receiver rebuilds M as the smallest
  value above the last one it accepted with those low bits (two candidates, 16 apart, so
  up to 31 lost frames resynchronise — beyond 20 the rig's command timeout has latched
  anyway). A replayed frame is older than the last accepted M, so its rebuilt freshness
  differs and its MAC fails.
* **Epoch**: sent in ``FreshnessSync`` (0x101, its own 32-bit MAC over DataId || Epoch)
  before a session's first command and in every restart; 100 ms ticks since 2025-01-01
  UTC, strictly above any epoch the rig accepted and above the rig's power-up floor (its
  own clock at power-up; a real node keeps the last epoch in non-volatile memory
  instead). A sync that is not newer is a replay and refused; after an accepted sync M
  starts again at the next E2E counter. A recording of an earlier session (its sync
  included) is therefore refused by a rig that was started after it.

Keys: 16 bytes (AES-128), 32 hexadecimal digits in a file (``#`` comments allowed) named
by the bus profile's ``key_file`` (:func:`load_key`); never in the DBC. The test key
:data:`TEST_KEY_FILE` (``drivers/keys/test.key``, published, therefore worthless as a
secret) is refused on any bus that can reach hardware (:func:`check_key_use`).
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

from cryptography.hazmat.primitives import cmac
from cryptography.hazmat.primitives.ciphers import algorithms

from ..errors import PendhilError
from . import e2e
from .codec import FrameCodec
from .contract import drivers_dir

#: Epoch ticks: 100 ms since 2025-01-01T00:00:00Z (32 bits last until 2038-08).
EPOCH_BASE_S = 1_735_689_600
EPOCH_TICK_S = 0.1
#: MAC bytes on the wire (SecOCAuthInfoTruncLength 32 in the DBC).
MAC_BYTES = 4
#: The E2E counter is the truncated freshness value: its modulus.
FV_WRAP = 16
#: Interfaces that cannot reach hardware: the only ones the test key may be used on
#: (plus SocketCAN on a ``vcan*`` channel).
SIMULATED_INTERFACES = ("virtual", "remote")


class KeyFileError(PendhilError):
    """A key file is missing, unreadable, malformed, or the test key on a real bus."""


def published_key_file() -> Path:
    """The published test key of the simulated buses (``drivers/keys/test.key``)."""
    return drivers_dir() / "keys" / "test.key"


def load_key(path: str | Path) -> bytes:
    """The 16-byte AES-128 key in ``path``: 32 hex digits, whitespace and ``#`` comments
    ignored. Raises :class:`KeyFileError` naming the file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise KeyFileError(f"cannot read the key file {p}: {exc}") from None
    digits = "".join(line.split("#", 1)[0].strip() for line in text.splitlines())
    digits = "".join(digits.split())
    try:
        key = bytes.fromhex(digits)
    except ValueError:
        key = b""
    if len(key) != 16:
        raise KeyFileError(f"key file {p}: expected 32 hexadecimal digits (an AES-128 key), "
                           f"got {len(digits)} characters")
    return key


def is_simulated_bus(interface: str, channel: str) -> bool:
    """True for a bus that cannot reach a real rig: python-can's in-process ``virtual``,
    the loopback ``remote`` bridge, SocketCAN on a ``vcan*`` channel."""
    return interface in SIMULATED_INTERFACES or (interface == "socketcan" and
                                                 str(channel).startswith("vcan"))


def check_key_use(key: bytes, interface: str, channel: str, where: str) -> None:
    """Refuse the published test key on a bus that can reach hardware."""
    if key == load_key(published_key_file()) and not is_simulated_bus(interface, channel):
        raise KeyFileError(
            f"{where}: the test key ({published_key_file()}) is published and only for simulated "
            f"buses (virtual, remote, vcan*), not {interface}:{channel}; give the rig's own "
            "key_file in the profile")


def epoch_now(now: float | None = None) -> int:
    """The current epoch tick (100 ms since 2025-01-01 UTC) of the wall clock."""
    t = time.time() if now is None else now
    return max(0, int((t - EPOCH_BASE_S) / EPOCH_TICK_S))


class Mac:
    """AES-128-CMAC with the key set up once (each tag: a copy of the keyed state)."""

    def __init__(self, key: bytes) -> None:
        if len(key) != 16:
            raise KeyFileError(f"an AES-128 key has 16 bytes, got {len(key)}")
        self._base = cmac.CMAC(algorithms.AES(key))

    def tag(self, data: bytes) -> bytes:
        """The full 16-byte CMAC tag of ``data``."""
        c = self._base.copy()
        c.update(data)
        return c.finalize()


def _valve_input(frame_id: int, payload: bytes | bytearray, epoch: int, m: int) -> bytes:
    return (struct.pack(">H", frame_id) + bytes(payload[1:4]) +
            struct.pack(">II", epoch & 0xFFFFFFFF, m & 0xFFFFFFFF))


def _sync_input(frame_id: int, epoch: int) -> bytes:
    return struct.pack(">HI", frame_id, epoch & 0xFFFFFFFF)


_LAST_EPOCH = 0  # the last epoch any sender of this process used


@dataclass
class CommandSigner:
    """The controller's side: epochs, the message counter M, signed frames.

    :meth:`sync` starts a new epoch (strictly above the last one this process used and at
    least the wall clock's tick) with M = ``counter`` (the next E2E counter) and returns
    the ``FreshnessSync`` payload; :meth:`sign` writes the MAC of a ValveCmd payload
    (whose byte 1 already holds the counter M & 15) and its E2E CRC, then advances M."""

    key: bytes
    valve: FrameCodec
    sync_codec: FrameCodec
    epoch: int | None = None
    m: int = 0
    _mac: Mac = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._mac = Mac(self.key)

    def sync(self, counter: int, now: float | None = None) -> bytearray:
        global _LAST_EPOCH
        e = max(epoch_now(now), _LAST_EPOCH + 1, (self.epoch or 0) + 1)
        _LAST_EPOCH = e
        self.epoch = e
        self.m = counter & (FV_WRAP - 1)
        tag = self._mac.tag(_sync_input(self.sync_codec.frame_id, e))
        return bytearray(struct.pack("<I", e) + tag[:MAC_BYTES])

    def sign(self, payload: bytearray) -> bytearray:
        """MAC and CRC into ``payload`` (in place) for the current M; M advances."""
        if self.epoch is None:
            raise RuntimeError("CommandSigner.sign before sync()")
        m = self.m
        if (payload[1] & 0x0F) != (m & 0x0F):
            raise ValueError(f"the frame's counter {payload[1] & 0x0F} is not M mod 16 "
                             f"({m & 0x0F})")
        v = self.valve
        payload[4:8] = self._mac.tag(_valve_input(v.frame_id, payload, self.epoch, m))[
            :MAC_BYTES]
        payload[0] = e2e.profile2_crc(payload, v.data_ids[m & 0x0F])
        self.m = m + 1
        return payload

    @property
    def counter(self) -> int:
        """The E2E counter of the next frame (M mod 16)."""
        return self.m & 0x0F


#: Why a frame was refused by the authentication (keys of :attr:`CommandVerifier.refused`).
AUTH_KINDS = ("no_sync", "bad_mac", "stale_sync", "bad_sync_mac", "sync_length")
#: each refusal kind in words (the evidence of a latched CmdAuthError)
REFUSAL_TEXT = {"no_sync": "a command before any FreshnessSync (no valid freshness)",
                "bad_mac": "its MAC does not verify for the expected freshness (forged or "
                           "replayed)",
                "stale_sync": "its epoch is not newer than the last accepted one or the "
                              "rig's power-up (a replayed sync)",
                "bad_sync_mac": "its MAC does not verify (forged)",
                "sync_length": "wrong length"}


class CommandVerifier:
    """The rig's side: accepts a ``FreshnessSync`` newer than ``floor`` (and than the last
    one) and ValveCmd frames whose MAC verifies for the rebuilt freshness value.

    ``floor``: the lowest epoch accepted (default: the wall clock's tick now — the rig's
    power-up; a replay of a session recorded before it is refused)."""

    def __init__(self, key: bytes, valve: FrameCodec, sync_codec: FrameCodec,
                 floor: int | None = None) -> None:
        self._mac = Mac(key)
        self.valve = valve
        self.sync_codec = sync_codec
        self.floor = epoch_now() if floor is None else int(floor)
        self.epoch: int | None = None
        self.last_m: int | None = None
        self.refused = dict.fromkeys(AUTH_KINDS, 0)
        #: the kind of the last refusal (None before any)
        self.last_refusal: str | None = None
        self.syncs = 0

    def last_refusal_text(self) -> str:
        """Why the last frame was refused, in words (:data:`REFUSAL_TEXT`)."""
        kind = self.last_refusal
        return REFUSAL_TEXT.get(kind or "", str(kind))

    def sync(self, data: bytes | bytearray) -> str | None:
        """Take one FreshnessSync payload: None when accepted, else the refusal kind."""
        kind = self._sync(data)
        if kind is not None:
            self.refused[kind] += 1
            self.last_refusal = kind
        return kind

    def _sync(self, data: bytes | bytearray) -> str | None:
        if len(data) != self.sync_codec.length:
            return "sync_length"
        epoch = struct.unpack_from("<I", data, 0)[0]
        tag = self._mac.tag(_sync_input(self.sync_codec.frame_id, epoch))[:MAC_BYTES]
        if bytes(data[4:8]) != tag:
            return "bad_sync_mac"
        if epoch < self.floor or (self.epoch is not None and epoch <= self.epoch):
            return "stale_sync"
        self.epoch = epoch
        self.last_m = None
        self.syncs += 1
        return None

    def verify(self, data: bytes | bytearray) -> str | None:
        """One ValveCmd payload that passed E2E: None when authentic and fresh (the
        freshness moves on), else the refusal kind (counted)."""
        kind = self._verify(data)
        if kind is not None:
            self.refused[kind] += 1
            self.last_refusal = kind
        return kind

    def _verify(self, data: bytes | bytearray) -> str | None:
        if self.epoch is None:
            return "no_sync"
        c = data[1] & 0x0F
        base = -1 if self.last_m is None else self.last_m
        d = (c - base) % FV_WRAP or FV_WRAP
        got = bytes(data[4:8])
        for m in (base + d, base + d + FV_WRAP):
            tag = self._mac.tag(_valve_input(self.valve.frame_id, data, self.epoch, m))
            if tag[:MAC_BYTES] == got:
                self.last_m = m
                return None
        return "bad_mac"
