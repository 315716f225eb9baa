"""Every fault kind of the registry (:data:`pendhil.can.faults.REGISTRY`) changes the
traffic it claims to, with its default keys and no frame named (its direction's frames).

Each kind's claim is written here, independently of its strategy: what comes out of the
wrapper compared with what went in (which frames, in what order, which bytes, when). A
kind registered without a claim here fails, so a new kind comes with its test.
"""

from __future__ import annotations

import uuid

import can
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

from pendhil.can.contract import load_contract
from pendhil.can.faults import KINDS, REGISTRY, Fault, FaultBus, FaultParamError, fault_kind

C = load_contract()
ENC = C.encoder
N = 12  # frames sent, one per ms
DT = 0.001


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _frame(k: int) -> can.Message:
    return can.Message(arbitration_id=ENC.frame_id, is_extended_id=False,
                       data=ENC.pack_values(k & 15, 1, 1, 0.001 * k, 0.002 * k, k * DT))


Traffic = list[tuple[float, int, bytes]]  # (delivery time s, ID, payload)


def _rx(kind: str) -> tuple[Traffic, Traffic, Fault]:
    """(sent, delivered, fault) for N encoder frames through a FaultBus with ``kind``."""
    ch = f"registry-{uuid.uuid4().hex[:8]}"
    rig = can.Bus(interface="virtual", channel=ch)
    clock = Clock()
    fault = Fault(kind)
    sent: Traffic = []
    out: Traffic = []
    with FaultBus(can.Bus(interface="virtual", channel=ch), [fault], clock=clock) as fb:
        for k in range(N):
            clock.t = k * DT
            m = _frame(k)
            rig.send(m)
            sent.append((clock.t, m.arbitration_id, bytes(m.data)))
            while (r := fb.recv(0.0)) is not None:
                out.append((clock.t, r.arbitration_id, bytes(r.data)))
        clock.t = 1.0  # past every delay: what is held back comes out
        while (r := fb.recv(0.0)) is not None:
            out.append((clock.t, r.arbitration_id, bytes(r.data)))
    rig.shutdown()
    return sent, out, fault


def _tx(kind: str) -> tuple[int, Traffic, Fault]:
    """(sends refused, frames the rig got, fault) for N valve commands sent through a
    FaultBus with ``kind``."""
    ch = f"registry-{uuid.uuid4().hex[:8]}"
    rig = can.Bus(interface="virtual", channel=ch)
    clock = Clock()
    fault = Fault(kind)
    refused = 0
    with FaultBus(can.Bus(interface="virtual", channel=ch), [fault], clock=clock) as fb:
        for k in range(N):
            clock.t = k * DT
            try:
                fb.send(can.Message(arbitration_id=C.valve.frame_id, is_extended_id=False,
                                    data=bytes(8)))
            except can.CanOperationError:
                refused += 1
    got: Traffic = []
    while (r := rig.recv(0.0)) is not None:
        got.append((0.0, r.arbitration_id, bytes(r.data)))
    rig.shutdown()
    return refused, got, fault


def _payloads(t: Traffic) -> list[bytes]:
    return [d for _, _, d in t]


def _valid(d: bytes) -> bool:
    """cantools' profile-2 reference accepts the frame's CRC."""
    return d[0] == compute_profile2_crc(d, ENC.data_ids[d[1] & 15])


def _drop(sent: Traffic, out: Traffic) -> None:
    s, o = _payloads(sent), _payloads(out)
    assert 0 < len(o) < len(s)
    it = iter(s)
    assert all(any(x == y for y in it) for x in o)  # a subsequence: order kept


def _burst(sent: Traffic, out: Traffic) -> None:
    assert _payloads(out) == _payloads(sent)[5:]  # default n = 5, one burst


def _delay(sent: Traffic, out: Traffic) -> None:
    assert _payloads(out) == _payloads(sent)
    assert all(to >= ts + 0.002 - 1e-12 for (ts, _, _), (to, _, _) in zip(sent, out,
                                                                         strict=True))


def _duplicate(sent: Traffic, out: Traffic) -> None:
    assert _payloads(out) == [d for d in _payloads(sent) for _ in (0, 1)]


def _reorder(sent: Traffic, out: Traffic) -> None:
    s = _payloads(sent)
    assert _payloads(out) == [s[i ^ 1] for i in range(len(s))]


def _corrupt(sent: Traffic, out: Traffic) -> None:
    assert len(out) == len(sent)
    for a, b in zip(_payloads(sent), _payloads(out), strict=True):
        diff = [x ^ y for x, y in zip(a, b, strict=True) if x != y]
        assert diff == [0x5A]
        assert not _valid(b)


def _dlc(sent: Traffic, out: Traffic) -> None:
    assert _payloads(out) == [d[:-1] for d in _payloads(sent)]


def _stuck_counter(sent: Traffic, out: Traffic) -> None:
    o = _payloads(out)
    assert len(o) == len(sent)
    assert {d[1] & 15 for d in o} == {0}  # frozen at the first frame's counter
    assert all(_valid(d) for d in o)  # and still protected
    assert [d[2:] for d in o] == [d[2:] for d in _payloads(sent)]


def _flood(sent: Traffic, out: Traffic) -> None:
    ids = [i for _, i, _ in out]
    assert ids.count(0x7FF) == 4 * len(sent)
    assert [d for _, i, d in out if i != 0x7FF] == _payloads(sent)


def _silence(sent: Traffic, out: Traffic) -> None:
    assert out == []


#: kind → its claim on (sent, delivered) for the frames the rig sends
RX_CLAIMS = {"drop": _drop, "burst": _burst, "delay": _delay, "duplicate": _duplicate,
             "reorder": _reorder, "corrupt": _corrupt, "dlc": _dlc,
             "stuck-counter": _stuck_counter, "flood": _flood, "silence": _silence}
#: kinds whose claim is on the controller's sends: every send refused, nothing on the bus
TX_CLAIMS = {"send-error"}


def test_every_registered_kind_has_a_claim_and_every_claim_a_kind() -> None:
    assert set(KINDS) == set(REGISTRY) == set(RX_CLAIMS) | TX_CLAIMS
    assert {k for k, v in REGISTRY.items() if v.direction == "tx"} == TX_CLAIMS


@pytest.mark.parametrize("kind", sorted(RX_CLAIMS))
def test_a_kind_changes_the_rig_frames_as_it_claims(kind: str) -> None:
    sent, out, fault = _rx(kind)
    assert out != [(t, i, d) for t, i, d in sent]  # it changed something
    RX_CLAIMS[kind](sent, out)
    assert fault.hits > 0


@pytest.mark.parametrize("kind", sorted(TX_CLAIMS))
def test_a_kind_refuses_the_controllers_sends_as_it_claims(kind: str) -> None:
    refused, got, fault = _tx(kind)
    assert refused == N and got == [] and fault.hits == N


@pytest.mark.parametrize("kind", sorted(RX_CLAIMS))
def test_a_rig_side_kind_leaves_the_controllers_sends_alone(kind: str) -> None:
    refused, got, _ = _tx(kind)
    assert refused == 0 and len(got) == N


def test_a_kind_is_named_once_and_an_unknown_one_is_a_named_error() -> None:
    with pytest.raises(ValueError, match="registered twice"):
        fault_kind("drop", "again")(lambda ctx, f, rel, m: [(rel, m)])
    with pytest.raises(FaultParamError, match="unknown fault kind 'jam'"):
        Fault("jam").check()
