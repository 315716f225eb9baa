"""E2E profile 2 protection checked against cantools' reference and the CRC8H2F check value."""

from __future__ import annotations

import random

import pytest
from cantools.autosar.end_to_end import check_profile2_crc, compute_profile2_crc
from cantools.database.can.formats.arxml.end_to_end_properties import AutosarEnd2EndProperties
from cantools.database.can.formats.arxml.message_specifics import AutosarMessageSpecifics

from pendhil.can import e2e
from pendhil.can.contract import load_contract
from pendhil.can.e2e import E2EReceiver, FrameClass

CONTRACT = load_contract()


def test_crc8h2f_check_value():
    # AUTOSAR SWS CRC Library: CRC8H2F check value of "123456789" is 0xDF
    assert e2e.crc8h2f(b"123456789") == 0xDF
    crc = pytest.importorskip("crccheck.crc")  # the independent CRC-8 oracle
    data = bytes(range(40))
    assert e2e.crc8h2f(data) == crc.Crc8Autosar().calc(data)


@pytest.mark.parametrize("role", list(CONTRACT.frames))
def test_profile2_matches_cantools_reference(role):
    codec = CONTRACT.frames[role]
    msg = CONTRACT.db.get_message_by_frame_id(codec.frame_id)
    # give the cantools message the AUTOSAR E2E properties the DBC attribute describes
    spec = AutosarMessageSpecifics()
    props = AutosarEnd2EndProperties()
    props.data_ids = list(codec.data_ids)
    props.payload_length = codec.length
    props.category = "Profile2"
    spec._e2e = props
    msg.autosar = spec
    try:
        rng = random.Random(3)
        for counter in range(16):
            for _ in range(50):
                payload = bytearray(rng.randbytes(codec.length))
                e2e.protect(payload, counter, codec.data_ids)
                assert payload[1] & 0x0F == counter
                assert payload[0] == compute_profile2_crc(bytes(payload), msg)
                assert check_profile2_crc(bytes(payload), msg) is True
                assert e2e.check(payload, codec.data_ids)
    finally:
        msg.autosar = None


def test_every_frame_has_its_own_data_ids():
    all_ids = [d for c in CONTRACT.frames.values() for d in c.data_ids]
    assert len(set(all_ids)) == len(all_ids)


def test_masquerading_frame_fails_the_check():
    enc, pres = CONTRACT.encoder, CONTRACT.pressure
    payload = enc.pack_values(5, 1, 1, 0.01, 0.02, 0.0)
    assert e2e.check(payload, enc.data_ids)
    assert not e2e.check(payload, pres.data_ids)  # same bytes under another frame's ID


def test_every_single_byte_corruption_is_detected():
    codec = CONTRACT.pressure
    payload = codec.pack_values(7, 1, 1, 1, 3e5, 2e5, 1e6, 0.0128)
    for i in range(codec.length):
        for mask in range(1, 256):
            bad = bytearray(payload)
            bad[i] ^= mask
            assert not e2e.check(bad, codec.data_ids), (i, mask)


def _frames(codec, counters):
    return [codec.pack_values(c, 1, 0, 5.0, 0) for c in counters]


def test_receiver_classifies_counter_deltas():
    v = CONTRACT.valve
    rx = E2EReceiver(v.data_ids, v.length, max_delta=3)
    seq = [0, 1, 1, 3, 2, 4, 1, 12, 13, 14]
    got = [rx.classify(f) for f in _frames(v, seq)]
    assert got == [
        (FrameClass.OK, True),  # first frame
        (FrameClass.OK, True),
        (FrameClass.REPEATED, False),
        (FrameClass.WRONG_SEQUENCE, True),  # 2 skipped, newer data used
        (FrameClass.OUT_OF_ORDER, False),  # the skipped 2 after all: late, old data
        (FrameClass.OK, True),
        (FrameClass.WRONG_SEQUENCE, False),  # 1 again: a step back to a frame already seen
        (FrameClass.WRONG_SEQUENCE, False),  # 8 ahead: beyond max_delta
        (FrameClass.OK, True),  # 13 follows 12: resynchronised
        (FrameClass.OK, True),
    ]
    assert rx.lost == 0  # the frame 2 arrived late: nothing was lost
    assert rx.counts[FrameClass.WRONG_SEQUENCE] == 3
    assert rx.counts[FrameClass.OUT_OF_ORDER] == 1


@pytest.mark.parametrize("seq, lost, late", [
    ([0, 2, 1, 4, 3, 6, 5], 0, 3),  # pairs swapped: a jump and a late frame each, none lost
    ([0, 3, 1, 2, 4], 0, 2),  # two skipped, both arrive late
    ([0, 3, 4, 5, 6, 7, 1], 2, 0),  # a skipped frame 6 frames late: out of the window, lost
    ([0, 2, 4, 6, 8], 4, 0),  # every other frame dropped
    ([0, 2, 2, 1], 0, 1),  # a duplicate of the newest, then the late one
    # 1 skipped, then the counter runs away (rejected jumps) and wraps: the next 1 is a new
    # frame 15 frames on, not the late one
    ([0, 2, 7, 9, 11, 13, 15, 1], 1, 0),
])
def test_receiver_window_tells_late_from_lost(seq, lost, late):
    v = CONTRACT.valve
    rx = E2EReceiver(v.data_ids, v.length, max_delta=3)
    for f in _frames(v, seq):
        rx.classify(f)
    # lost = counters never seen while they were within max_delta of the newest
    assert (rx.lost, rx.counts[FrameClass.OUT_OF_ORDER]) == (lost, late)


def test_receiver_length_and_crc():
    v = CONTRACT.valve
    rx = E2EReceiver(v.data_ids, v.length)
    good = v.pack_values(0, 1, 0, 5.0, 0)
    assert rx.classify(good[:3]) == (FrameClass.WRONG_LENGTH, False)
    assert rx.classify(bytes(good) + b"\0") == (FrameClass.WRONG_LENGTH, False)
    bad = bytearray(good)
    bad[2] ^= 0x10
    assert rx.classify(bad) == (FrameClass.CRC_ERROR, False)
    assert rx.classify(good) == (FrameClass.OK, True)
