"""The authentication of the valve commands (pendhil.can.secoc) against independent answers:
RFC 4493's AES-CMAC test vectors, the DBC's layout read by cantools, and the freshness
rules (replay, stale sync, lost frames) written out by hand."""

from __future__ import annotations

import struct

import cantools
import pytest

from pendhil.can import e2e
from pendhil.can.contract import load_contract
from pendhil.can.profiles import ProfileError, load_profile, parse_bus_kwargs, resolve_profile
from pendhil.can.secoc import (
    CommandSigner,
    CommandVerifier,
    KeyFileError,
    Mac,
    check_key_use,
    epoch_now,
    load_key,
    published_key_file,
)

C = load_contract()
V = C.valve
KEY = load_key(published_key_file())

# RFC 4493 section 4: K = 2b7e1516 28aed2a6 abf71588 09cf4f3c
RFC_KEY = bytes.fromhex("2b7e151628aed2a6abf7158809cf4f3c")
RFC_M = bytes.fromhex("6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
                      "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710")


@pytest.mark.parametrize("n, tag", [
    (0, "bb1d6929e95937287fa37d129b756746"),
    (16, "070a16b46b4d4144f79bdd9dd04a287c"),
    (40, "dfa66747de9ae63030ca32611497c827"),
    (64, "51f0bebf7e3b9d92fc49741779363cfe"),
])
def test_cmac_matches_rfc4493(n, tag):
    assert Mac(RFC_KEY).tag(RFC_M[:n]).hex() == tag


def _pair(floor: int | None = None) -> tuple[CommandSigner, CommandVerifier]:
    return CommandSigner(KEY, V, C.sync), CommandVerifier(KEY, V, C.sync, floor)


def _frame(s: CommandSigner, enable: int = 1, volts: float = 5.5) -> bytearray:
    return s.sign(V.pack_values(s.counter, enable, 0, volts, 0))


def test_a_signed_frame_is_what_the_dbc_and_the_readme_say():
    s, v = _pair()
    sync = s.sync(0)
    assert v.sync(sync) is None and v.epoch == s.epoch
    data = _frame(s)
    # the MAC: the first 4 bytes of AES-CMAC(key, ID BE16 || bytes 1..3 || epoch BE32 ||
    # M BE32), in tag order in bytes 4..7 — computed here from the RFC-checked primitive
    msg = struct.pack(">H", V.frame_id) + bytes(data[1:4]) + struct.pack(">II", s.epoch, 0)
    assert bytes(data[4:8]) == Mac(KEY).tag(msg)[:4]
    # E2E over the whole frame, MAC included; cantools decodes the MAC as one integer
    assert e2e.check(data, V.data_ids)
    db = cantools.database.load_file(str(C.path))
    sig = db.decode_message(V.frame_id, bytes(data), decode_choices=False)
    assert sig["ValveCmd_Mac"] == int.from_bytes(data[4:8], "little") and sig["Enable"] == 1
    sync_sig = db.decode_message(C.sync.frame_id, bytes(sync))
    assert sync_sig["Epoch"] == s.epoch
    assert v.verify(data) is None and v.last_m == 0


def test_freshness_moves_on_and_a_replay_fails():
    s, v = _pair()
    v.sync(s.sync(0))
    frames = [_frame(s) for _ in range(40)]
    for f in frames[:20]:
        assert v.verify(f) is None
    # every old frame fails: its freshness is behind the last accepted M
    for f in frames[:20]:
        assert v.verify(f) == "bad_mac"
    assert v.verify(frames[20]) is None  # and the genuine stream goes on
    assert v.refused["bad_mac"] == 20


@pytest.mark.parametrize("lost", [1, 3, 15, 16, 31])
def test_lost_frames_up_to_31_resynchronise(lost):
    s, v = _pair()
    v.sync(s.sync(0))
    assert v.verify(_frame(s)) is None
    for _ in range(lost):
        _frame(s)  # sent, never arrived
    assert v.verify(_frame(s)) is None and v.last_m == lost + 1


def test_32_lost_frames_need_a_new_sync():
    s, v = _pair()
    v.sync(s.sync(0))
    for _ in range(33):
        _frame(s)
    assert v.verify(_frame(s)) == "bad_mac"
    assert v.sync(s.sync(s.counter)) is None
    assert v.verify(_frame(s)) is None


def test_sync_rules():
    s, v = _pair()
    first = s.sync(3)
    assert v.verify(_frame(s)) == "no_sync"  # nothing before a sync
    assert v.sync(first) is None
    assert v.sync(first) == "stale_sync"  # the same epoch again: a replay
    forged = bytearray(first)
    forged[0] ^= 1  # another epoch, the old MAC
    assert v.sync(forged) == "bad_sync_mac"
    assert v.sync(bytes(7)) == "sync_length"
    newer = s.sync(s.counter)
    assert v.sync(newer) is None and v.epoch == s.epoch
    # a rig powered up after a recording refuses the recording's sync
    late = CommandVerifier(KEY, V, C.sync, floor=s.epoch + 1)
    assert late.sync(newer) == "stale_sync"
    assert CommandVerifier(KEY, V, C.sync).floor == pytest.approx(epoch_now(), abs=2)


def test_another_key_never_verifies():
    s = CommandSigner(bytes(range(16)), V, C.sync)
    v = CommandVerifier(KEY, V, C.sync)
    assert v.sync(s.sync(0)) == "bad_sync_mac"
    v2 = CommandVerifier(bytes(range(16)), V, C.sync)
    assert v2.sync(s.sync(0)) is None


# ---- keys and profiles ---------------------------------------------------------------
def test_key_files(tmp_path):
    good = tmp_path / "k.key"
    good.write_text("# a comment\n00112233 44556677\n8899aabb ccddeeff  # trailing\n")
    assert load_key(good) == bytes.fromhex("00112233445566778899aabbccddeeff")
    for text in ("0011", "zz" * 16, "00" * 17):
        bad = tmp_path / "bad.key"
        bad.write_text(text)
        with pytest.raises(KeyFileError, match="32 hexadecimal digits"):
            load_key(bad)
    with pytest.raises(KeyFileError, match="cannot read"):
        load_key(tmp_path / "missing.key")


def test_the_test_key_only_on_simulated_buses(tmp_path):
    for interface, channel in (("virtual", "x"), ("remote", "ws://127.0.0.1:1/"),
                               ("socketcan", "vcan0")):
        check_key_use(KEY, interface, channel, "t")
    for interface, channel in (("socketcan", "can0"), ("pcan", "PCAN_USBBUS1"),
                               ("slcan", "/dev/ttyACM0")):
        with pytest.raises(KeyFileError, match="published"):
            check_key_use(KEY, interface, channel, "t")
    # a real key is fine anywhere
    check_key_use(bytes(range(16)), "pcan", "PCAN_USBBUS1", "t")
    # the shipped virtual profile switched to an adapter keeps its test key: refused
    with pytest.raises(KeyFileError, match="published"):
        resolve_profile("virtual", interface="pcan", channel="PCAN_USBBUS1").key()


@pytest.mark.parametrize("name", ["pcan-usb", "slcan"])
def test_real_rig_profiles_have_no_default_key(name, tmp_path):
    p = load_profile(name)
    assert p.key_file is None
    with pytest.raises(KeyFileError, match="names no key_file"):
        p.key()
    own = tmp_path / "rig.key"
    own.write_text("0f" * 16)
    assert resolve_profile(name, key_file=own).key() == bytes([0x0F] * 16)


@pytest.mark.parametrize("name", ["virtual", "vcan0", "remote"])
def test_simulated_profiles_use_the_published_test_key(name):
    assert load_profile(name).key() == KEY


def test_the_dbc_holds_no_key():
    text = C.path.read_text()
    assert KEY.hex() not in text.lower() and "key_file" in text


def test_bus_kwargs():
    assert parse_bus_kwargs("host=127.0.0.1,port=29536, fd=true,x=1.5") == {
        "host": "127.0.0.1", "port": 29536, "fd": True, "x": 1.5}
    for bad in ("host", "=1", "a b=1"):
        with pytest.raises(ProfileError, match="KEY=VALUE"):
            parse_bus_kwargs(bad)
    p = resolve_profile("virtual", bus_kwargs={"preserve_timestamps": True})
    assert p.options["preserve_timestamps"] is True


def test_an_interface_that_needs_keyword_arguments_is_a_named_error(capsys, tmp_path):
    from pendhil.cli import main

    own = tmp_path / "rig.key"
    own.write_text("0f" * 16)
    rc = main(["hil", "--interface", "socketcand", "--channel", "can0", "--key-file",
               str(own), "--no-log", "--duration", "0.1"])
    err = capsys.readouterr().err
    assert rc == 2 and "pendhil: error:" in err and "Traceback" not in err
    assert "--bus-kwargs" in err and "host" in err


def test_the_readmes_worked_example():
    # drivers/README.md, "E2E protection": the test key, epoch 0x12345678, M = 0 and 1
    s = CommandSigner(KEY, V, C.sync)
    s.epoch, s.m = 0x12345678, 0
    assert s.sign(V.pack_values(0, 1, 0, 5.0, 0)).hex(" ") == "9b 10 a8 61 bf 4d 3c b1"
    assert s.sign(V.pack_values(1, 1, 0, 6.25, 0)).hex(" ") == "f4 11 12 7a a1 ad c1 7f"
    # the CRC over bytes 1..7 and DataIDList[0] = 0x10, by cantools' own profile-2 CRC
    from cantools.autosar.end_to_end import compute_profile2_crc

    data = bytes.fromhex("9b10a861bf4d3cb1")
    assert compute_profile2_crc(data, V.data_ids[0]) == 0x9B


@pytest.mark.parametrize("argv, words", [
    (["--profile", "pcan-usb"], "names no key_file"),  # a real rig's profile: no default
    (["--interface", "pcan", "--channel", "PCAN_USBBUS1"], "published"),  # the test key
])
def test_no_key_or_the_test_key_on_a_real_bus_stops_before_the_bus_opens(argv, words,
                                                                           capsys):
    from pendhil.cli import main

    rc = main(["hil", *argv, "--no-log", "--duration", "0.1"])
    err = capsys.readouterr().err
    assert rc == 2 and "pendhil: error: " in err and words in err, err
    assert "cannot open bus" not in err and "Traceback" not in err
