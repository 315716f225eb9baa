"""The fault-injection bus and the --fault SPEC grammar.

Each kind is checked on the frames that come out of the wrapper: which ones, in what
order, with what bytes — against counters and CRCs recomputed independently with
cantools' profile-2 reference.
"""

from __future__ import annotations

import uuid

import can
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

from pendhil.can import e2e
from pendhil.can.contract import load_contract
from pendhil.can.faults import KINDS, Fault, FaultBus
from pendhil.hil.spec import FaultSpecError, parse_fault

C = load_contract()
ENC, PRES, VALVE = C.encoder, C.pressure, C.valve


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


@pytest.fixture()
def buses():
    ch = f"faults-{uuid.uuid4().hex[:8]}"
    a = can.Bus(interface="virtual", channel=ch)
    b = can.Bus(interface="virtual", channel=ch)
    yield a, b
    a.shutdown()
    b.shutdown()


def _enc(counter):
    return can.Message(arbitration_id=ENC.frame_id, data=ENC.pack_values(counter, 1, 1, 0.01,
                                                                         0.02, 0.0),
                       is_extended_id=False)


def _through(buses, faults, n=10, dt=0.001, seed=0, frame=_enc):
    """Send n frames from the rig side (one per dt) and collect what the wrapper yields
    (on a fresh pair of buses each call: the FaultBus shuts down the bus it wraps)."""
    ch = f"faults-{uuid.uuid4().hex[:8]}"
    rig = can.Bus(interface="virtual", channel=ch)
    clock = Clock()
    out = []
    with FaultBus(can.Bus(interface="virtual", channel=ch), faults, clock=clock,
                  seed=seed) as fb:
        for k in range(n):
            clock.t = k * dt
            rig.send(frame(k & 15))
            while (m := fb.recv(0.0)) is not None:
                out.append((clock.t, m))
        clock.t = 1.0
        while (m := fb.recv(0.0)) is not None:
            out.append((clock.t, m))
    rig.shutdown()
    return out


def _counters(out):
    return [m.data[1] & 15 for _, m in out if m.arbitration_id == ENC.frame_id]


def test_no_fault_is_transparent(buses):
    assert _counters(_through(buses, [])) == list(range(10))


def test_drop_is_seeded_and_windowed(buses):
    f = [Fault("drop", "encoder", 0.003, 0.008, {"p": 0.5})]
    a = _counters(_through(buses, f, seed=7))
    b = _counters(_through(buses, [Fault("drop", "encoder", 0.003, 0.008, {"p": 0.5})],
                           seed=7))
    assert a == b  # same seed, same faults
    assert a[:3] == [0, 1, 2] and a[-2:] == [8, 9]  # only inside [3 ms, 8 ms)
    assert len(a) < 10


def test_burst_drops_n_in_a_row(buses):
    assert _counters(_through(buses, [Fault("burst", "encoder", 0.002, None, {"n": 3})])) == \
        [0, 1, 5, 6, 7, 8, 9]


def test_silence_of_one_frame_spares_the_others(buses):
    def both(k):
        return _enc(k) if k % 2 == 0 else can.Message(
            arbitration_id=PRES.frame_id, data=PRES.pack_values(k, 1, 1, 1, 5e5, 5e5, 1e6, 0.0),
            is_extended_id=False)
    out = _through(buses, [Fault("silence", "encoder", 0.0)], frame=both)
    assert {m.arbitration_id for _, m in out} == {PRES.frame_id}


def test_delay_holds_frames_back(buses):
    out = _through(buses, [Fault("delay", "encoder", 0.0, None, {"d": 0.0025})], n=5)
    # a frame sent at k ms comes out at the first recv at or after k + 2.5 ms
    assert [(round(t * 1e3), m.data[1] & 15) for t, m in out] == [(3, 0), (4, 1),
                                                                  (1000, 2), (1000, 3),
                                                                  (1000, 4)]


def test_duplicate_and_reorder(buses):
    assert _counters(_through(buses, [Fault("duplicate", "encoder", 0.0)], n=3)) == \
        [0, 0, 1, 1, 2, 2]
    assert _counters(_through(buses, [Fault("reorder", "encoder", 0.0)], n=6)) == \
        [1, 0, 3, 2, 5, 4]


def test_reorder_releases_a_held_frame_when_the_window_closes(buses):
    out = _through(buses, [Fault("reorder", "encoder", 0.0, 0.0025)], n=5)
    assert _counters(out) == [1, 0, 2, 3, 4]


def test_corrupt_breaks_the_crc(buses):
    out = _through(buses, [Fault("corrupt", "encoder", 0.0, None, {"byte": 4})], n=4)
    for _, m in out:
        assert not e2e.check(m.data, ENC.data_ids)
        c = m.data[1] & 15
        assert m.data[0] != compute_profile2_crc(bytes(m.data), ENC.data_ids[c]) or \
            bytes(m.data) != bytes(_enc(c).data)


def test_dlc_changes_the_length(buses):
    assert {len(m.data) for _, m in _through(buses, [Fault("dlc", None, 0.0)], n=3)} == {7}
    def valve(k):
        return can.Message(arbitration_id=VALVE.frame_id, data=VALVE.pack_values(k, 1, 0, 5.0, 0),
                           is_extended_id=False)
    out = _through(buses, [Fault("dlc", "valve", 0.0, None, {"extend": 1})], n=3, frame=valve)
    assert {len(m.data) for _, m in out} == {7}  # the 8-byte valve frame is cut too
    # an 8-byte frame cannot grow (classical CAN): it is cut instead
    assert {len(m.data) for _, m in _through(buses, [Fault("dlc", None, 0.0, None,
                                                           {"extend": 1})], n=3)} == {7}


def test_stuck_counter_keeps_a_valid_crc(buses):
    out = _through(buses, [Fault("stuck-counter", "encoder", 0.004)], n=8)
    assert _counters(out) == [0, 1, 2, 3, 4, 4, 4, 4]
    for _, m in out:  # cantools' reference accepts every one of them
        assert m.data[0] == compute_profile2_crc(bytes(m.data), ENC.data_ids[m.data[1] & 15])


def test_flood_adds_unknown_ids(buses):
    out = _through(buses, [Fault("flood", None, 0.0, 0.002, {"n": 3, "id": 0x7FE})], n=4)
    ids = [m.arbitration_id for _, m in out]
    assert ids.count(0x7FE) == 6 and ids.count(ENC.frame_id) == 4


def test_send_error_and_tx_faults(buses):
    rig, ctrl = buses
    clock = Clock()
    fb = FaultBus(ctrl, [Fault("send-error", None, 0.001, 0.002),
                         Fault("corrupt", "valve", 0.003, 0.004, {"byte": 2})], clock=clock)
    results = []
    for k in range(5):
        clock.t = k * 0.001
        msg = can.Message(arbitration_id=VALVE.frame_id, data=VALVE.pack_values(k, 1, 0, 5.0, 0),
                          is_extended_id=False)
        try:
            fb.send(msg)
            results.append("sent")
        except can.CanOperationError:
            results.append("error")
    assert results == ["sent", "error", "sent", "sent", "sent"]
    got = [rig.recv(0.1) for _ in range(4)]
    assert [e2e.check(m.data, VALVE.data_ids) for m in got] == [True, True, False, True]
    fb.shutdown()


def test_rx_faults_do_not_touch_tx_and_vice_versa(buses):
    # a silence with no frame named is "the whole rig": it does not stop our commands
    rig, ctrl = buses
    clock = Clock()
    fb = FaultBus(ctrl, [Fault("silence", None, 0.0)], clock=clock)
    fb.send(can.Message(arbitration_id=VALVE.frame_id, data=VALVE.pack_values(0, 1, 0, 5.0, 0),
                        is_extended_id=False))
    assert rig.recv(0.1) is not None
    rig.send(_enc(0))
    assert fb.recv(0.01) is None
    fb.shutdown()


# ---- the SPEC grammar ------------------------------------------------------------------
def test_spec_examples_of_the_issue():
    f = parse_fault("silence@1.0")
    assert (f.kind, f.frame, f.start, f.end, f.params) == ("silence", None, 1.0, None, {})
    f = parse_fault("drop:encoder@2-4,p=0.3")
    assert (f.kind, f.frame, f.start, f.end, f.params) == ("drop", "encoder", 2.0, 4.0,
                                                           {"p": 0.3})
    f = parse_fault("corrupt:pressure@1.5-1.6")
    assert (f.kind, f.frame, f.start, f.end) == ("corrupt", "pressure", 1.5, 1.6)
    assert parse_fault("flood@0.5,id=0x700,n=2").params == {"id": 0x700, "n": 2}
    for kind in KINDS:
        assert parse_fault(f"{kind}@0").kind == kind


@pytest.mark.parametrize("spec, fragment", [
    ("explode@1", "unknown kind 'explode'"),
    ("drop:gearbox@1", "unknown frame 'gearbox'"),
    ("drop@4-2", "END 2 must be after START 4"),
    ("drop@1,q=3", "drop has no key 'q'"),
    ("drop@1,p=2", "p=2 outside 0..1"),
    ("drop@1,p=x", "p='x' is not a number"),
    ("drop", "expected KIND[:FRAME]@START"),
    ("send-error:encoder@1", "send-error acts on frames the controller sends"),
    ("silence@1,p", "'p' is not key=value"),
])
def test_spec_errors_name_the_problem(spec, fragment):
    with pytest.raises(FaultSpecError, match=None) as exc:
        parse_fault(spec)
    assert fragment in str(exc.value)


#: SPECs that parsed before and then crashed, hung or did nothing: each is a named error
BAD_VALUES = [
    ("burst@1,n=nan", "n=nan is not a finite number"),
    ("burst@1,n=inf", "n=inf is not a finite number"),
    ("burst@1,n=-5", "n=-5 outside 1..1000000"),
    ("burst@1,n=2.5", "n=2.5 is not a whole number"),
    ("corrupt@1,byte=nan", "byte=nan is not a finite number"),
    ("corrupt@1,mask=1e999", "mask=inf is not a finite number"),
    ("corrupt@1,byte=99", "byte=99 outside 0..7"),
    ("corrupt:valve@1,byte=8", "byte=8 outside 0..7"),  # every frame has 8 bytes now
    ("corrupt@1,mask=0", "mask=0x0 outside 0x1..0xff"),
    ("flood@1,id=nan", "id=nan is not a finite number"),
    ("flood@1,id=-1", "id=-1 outside 0x0..0x7ff"),
    ("flood@1,id=0x800", "id=0x800 outside 0x0..0x7ff"),
    ("flood@1,id=0x110", "id=0x110 is the DBC's Encoder"),
    ("flood@1,n=-3", "n=-3 outside 1..64"),
    ("delay@1,d=nan", "d=nan is not a finite number"),
    ("delay@1,d=-0.001", "d=-0.001 outside 0..60 s"),
    ("dlc@1,extend=2", "extend=2 outside 0..1"),
    ("drop@1e999", "the window must be finite"),
]


@pytest.mark.parametrize("spec, fragment", BAD_VALUES)
def test_values_outside_their_type_or_range_are_named_errors(spec, fragment):
    with pytest.raises(FaultSpecError) as exc:
        parse_fault(spec)
    assert fragment in str(exc.value), str(exc.value)


@pytest.mark.parametrize("spec, fragment", BAD_VALUES[::3] + [BAD_VALUES[10]])
def test_the_cli_refuses_them_before_a_session(spec, fragment, tmp_path, capsys):
    from pendhil.cli import main

    rc = main(["hil", "--lockstep", "--duration", "0.05", "--fault", spec, "--out",
               str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "pendhil: error:" in err and fragment in err, err
    assert list(tmp_path.iterdir()) == []


def test_faults_built_in_code_are_checked_too():
    # the same table guards the programmatic API (FaultBus), not only the SPEC parser
    from pendhil.can.faults import FaultParamError

    bus = can.Bus(interface="virtual", channel="faults-check")
    try:
        with pytest.raises(FaultParamError, match="id=-1 outside"):
            FaultBus(bus, [Fault("flood", None, 0.0, None, {"id": -1})], clock=lambda: 0.0)
    finally:
        bus.shutdown()


def test_help_lists_every_key_with_type_range_and_default():
    from pendhil.can.faults import KEYS
    from pendhil.hil.spec import keys_help

    text = keys_help()
    for kind, keys in KEYS.items():
        assert kind in text
        for fk in keys:
            assert f"{fk.key}={fk.meaning}, {fk.type.__name__} {fk.range_text()}" in text
