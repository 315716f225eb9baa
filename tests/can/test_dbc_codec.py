"""The fast struct codec against cantools, over the full range of every signal of the DBC."""

from __future__ import annotations

import random

import cantools
import pytest

from pendhil.can.codec import DbcLayoutError, FrameCodec
from pendhil.can.contract import load_contract

CONTRACT = load_contract()
ROLES = list(CONTRACT.frames)
#: every frame of the DBC: the four roles and the freshness sync of the authentication
FRAMES = {**CONTRACT.frames, "sync": CONTRACT.sync}


def _raw_range(sig) -> range:
    if sig.is_signed:
        return range(-(1 << (sig.length - 1)), 1 << (sig.length - 1))
    return range(0, 1 << sig.length)


def test_dbc_has_the_contracted_frames():
    db = CONTRACT.db
    names = {m.name for m in db.messages}
    assert names == {"ValveCmd", "FreshnessSync", "Encoder", "Pressure", "RigStatus"}
    valve = db.get_message_by_name("ValveCmd")
    assert valve.senders == ["Controller"] and valve.cycle_time == 1
    v = valve.get_signal_by_name("Voltage")
    assert (v.minimum, v.maximum, v.unit) == (0, 10, "V")
    # neutral 5 V is exactly representable
    assert v.scale * round(5.0 / v.scale) == pytest.approx(5.0, abs=0)
    assert db.get_message_by_name("RigStatus").cycle_time == 10
    for m in db.messages:
        if m.name == "FreshnessSync":  # on event, its MAC protects it (no E2E)
            assert [s.name for s in m.signals] == ["Epoch", "FreshnessSync_Mac"] and \
                m.length == 8
            continue
        assert m.cycle_time, m.name
        assert m.signals[0].name == f"{m.name}_CRC" and m.signals[1].name == f"{m.name}_Counter"
    # classic 8-byte frames only, the valve command's MAC in its last 4 bytes
    assert all(m.length <= 8 for m in db.messages)
    mac = valve.get_signal_by_name("ValveCmd_Mac")
    assert (valve.length, mac.start, mac.length) == (8, 32, 32)
    # the encoder resolutions the comments document
    enc = db.get_message_by_name("Encoder")
    assert enc.get_signal_by_name("Position").scale == 1e-5
    assert enc.get_signal_by_name("Angle").scale == pytest.approx(2 * 3.141592653589793 / 40000)


@pytest.mark.parametrize("role", list(FRAMES))
def test_decode_matches_cantools_over_every_signal_range(role):
    codec = FRAMES[role]
    msg = CONTRACT.db.get_message_by_frame_id(codec.frame_id)
    rng = random.Random(1)
    for k, sig in enumerate(msg.signals):
        full = _raw_range(sig)
        # every raw value of 1..8-bit signals, every 3rd (plus both ends) of 16-bit ones,
        # 5000 spread over a 32-bit one (plus both ends)
        values = (list(full) if sig.length <= 8 else
                  list(full[::3]) + [full[-1]] if sig.length <= 16 else
                  list(full[::len(full) // 5000]) + [full[-1]])
        for raw in values:
            raws = [rng.choice(_raw_range(s)) for s in msg.signals]
            raws[k] = raw
            data = codec.pack_raw(raws)
            assert list(codec.unpack_raw(data)) == raws
            ref = msg.decode(bytes(data), decode_choices=False, scaling=False)
            assert [ref[s.name] for s in msg.signals] == raws
            if raw % 97 == 0 or raw in (full[0], full[-1]):
                phys = msg.decode(bytes(data), decode_choices=False)
                ours = codec.decode(data)
                for s, mine in zip(msg.signals, ours, strict=True):
                    assert mine == pytest.approx(phys[s.name], rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("role", ROLES)
def test_encode_matches_cantools(role):
    codec = CONTRACT.frames[role]
    msg = CONTRACT.db.get_message_by_frame_id(codec.frame_id)
    rng = random.Random(2)
    for _ in range(400):
        phys = {}
        for s in msg.signals:
            raw = rng.choice(_raw_range(s))
            value = raw * s.scale + s.offset
            if s.minimum is not None and s.maximum is not None:
                value = min(max(value, s.minimum), s.maximum)
            # an off-grid value: both must round to the same raw
            if s.scale != 1:
                value = min(max(value + rng.uniform(-0.45, 0.45) * s.scale, s.minimum),
                            s.maximum)
            phys[s.name] = value
        ref = msg.encode(phys, strict=True)
        assert bytes(codec.encode(phys)) == ref
        # the positional hot-path packer gives the same bytes once CRC/counter are applied
        counter = int(phys[f"{msg.name}_Counter"])
        fast = codec.pack_values(counter, *[phys[s.name] for s in msg.signals[2:]])
        assert bytes(fast[1:]) == ref[1:]


def test_encode_saturates_instead_of_wrapping():
    v = CONTRACT.valve
    hi = v.decode(v.pack_values(0, 1, 0, 1e6, 0))[v.index["Voltage"]]
    lo = v.decode(v.pack_values(0, 1, 0, -3.0, 0))[v.index["Voltage"]]
    assert lo == 0.0 and hi == pytest.approx(65535 * 0.0002)


def test_codec_refuses_layouts_it_cannot_express(tmp_path):
    dbc = tmp_path / "bad.dbc"
    dbc.write_text('VERSION ""\nNS_ :\nBS_:\nBU_: A\n'
                   'BO_ 1 Bad: 4 A\n SG_ CRC : 0|8@1+ (1,0) [0|255] "" A\n'
                   ' SG_ Counter : 8|4@1+ (1,0) [0|15] "" A\n'
                   ' SG_ Odd : 12|12@1+ (1,0) [0|4095] "" A\n')
    db = cantools.database.load_file(str(dbc))
    with pytest.raises(DbcLayoutError, match="Odd"):
        FrameCodec(db.get_message_by_name("Bad"), list(range(16)), 3, 0.001)


def test_every_crc_counter_and_valid_bit_is_commented():
    db = cantools.database.load_file(str(CONTRACT.path), strict=True)
    for msg in db.messages:
        for sig in msg.signals:
            if sig.name in (f"{msg.name}_CRC", f"{msg.name}_Counter") or \
                    sig.name.endswith("Valid"):
                assert sig.comment and len(sig.comment) > 30, (msg.name, sig.name)
    assert "CRC8H2F" in db.get_message_by_name("Encoder").get_signal_by_name(
        "Encoder_CRC").comment


def test_every_range_is_whole_counts():
    # a range end between two counts is a value no sender can put on the wire
    db = cantools.database.load_file(str(CONTRACT.path), strict=True)
    for msg in db.messages:
        for sig in msg.signals:
            for end in (sig.minimum, sig.maximum):
                counts = (end - sig.offset) / sig.scale
                assert abs(counts - round(counts)) < 1e-6, (msg.name, sig.name, end, counts)
    angle = CONTRACT.encoder.signals[CONTRACT.encoder.index["Angle"]]
    assert (angle.minimum / angle.scale, angle.maximum / angle.scale) == \
        pytest.approx((-32768, 32767), abs=1e-6)


def test_cantools_checks_our_crcs_once_given_the_data_ids():
    # the DBC's E2EDataIDList handed to cantools' own AUTOSAR E2E check
    from cantools.autosar.end_to_end import check_profile2_crc

    from pendhil.can.e2e import cantools_e2e

    db = cantools.database.load_file(str(CONTRACT.path), strict=True)
    for codec in CONTRACT.frames.values():
        msg = db.get_message_by_frame_id(codec.frame_id)
        assert check_profile2_crc(bytes(codec.length), msg) is None  # not from the DBC
        cantools_e2e(msg, codec.data_ids, codec.length)
        for counter in range(16):
            values = [0.0] * (len(codec.signals) - 2)
            payload = codec.pack_values(counter, *values)
            assert check_profile2_crc(bytes(payload), msg) is True
            payload[2] ^= 1
            assert check_profile2_crc(bytes(payload), msg) is False


def test_a_packer_by_signal_name_gives_the_dbc_order_packers_bytes():
    import random

    rng = random.Random(5)
    for codec in (CONTRACT.valve, CONTRACT.encoder, CONTRACT.pressure, CONTRACT.status):
        names = list(codec.names[2:])
        shuffled = rng.sample(names, len(names))
        values = {n: rng.uniform(0.0, 1.0) for n in names}
        by_name = codec.packer(*shuffled)(7, *[values[n] for n in shuffled])
        assert bytes(by_name) == bytes(codec.pack_values(7, *[values[n] for n in names]))


def test_a_packer_refuses_names_the_dbc_does_not_have_or_leaves_out():
    enc = CONTRACT.encoder
    with pytest.raises(DbcLayoutError, match="unknown \\['SampleTime'\\]"):
        enc.packer("PositionValid", "AngleValid", "Position", "Angle", "SampleTime")
    with pytest.raises(DbcLayoutError, match="missing \\['Angle'\\]"):
        enc.packer("PositionValid", "AngleValid", "Position", "Encoder_SampleTime")
