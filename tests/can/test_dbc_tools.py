"""The DBC's signal names are unique, so the tools that key signals by name alone read it
whole: cantools' SYM and KCD round trips keep every signal's layout, asammdf's bus-logging
extraction gives one channel per signal (before, ``CRC``, ``Counter``, ``SampleTime`` and
``Mac`` stood in several messages: the SYM round trip turned the Pressure frame's 8-bit
``SampleTime`` into the Encoder's 16-bit one and asammdf refused to pick a channel).

cantools cannot write ARXML (``dump_file`` raises "Unsupported output database format"),
so ARXML has no round trip here; drivers/README.md says so.
"""

from __future__ import annotations

import collections

import can
import cantools
import pytest

from pendhil.can.codec import SIGNAL_ROLES
from pendhil.can.contract import load_contract

C = load_contract()


def _layout(db: cantools.database.can.Database) -> dict[tuple[str, str], tuple[object, ...]]:
    return {(m.name, s.name): (m.frame_id, m.length, s.start, s.length, s.byte_order,
                               s.is_signed, s.scale, s.offset)
            for m in db.messages for s in m.signals}


def test_every_signal_name_is_unique_and_the_roles_are_prefixed() -> None:
    db = cantools.database.load_file(str(C.path), strict=True)
    names = collections.Counter(s.name for m in db.messages for s in m.signals)
    assert [n for n, k in names.items() if k > 1] == []
    for m in db.messages:  # the generic names only as <Message>_<role>
        for s in m.signals:
            assert s.name not in SIGNAL_ROLES.values(), (m.name, s.name)


@pytest.mark.parametrize("fmt", ["sym", "kcd", "dbc"])
def test_cantools_round_trip_keeps_every_signal(fmt: str, tmp_path) -> None:
    db = cantools.database.load_file(str(C.path), strict=True)
    out = tmp_path / f"pendulum.{fmt}"
    cantools.database.dump_file(db, str(out))
    back = cantools.database.load_file(str(out), strict=False)
    assert _layout(back) == _layout(db)


def test_asammdf_gives_one_channel_per_signal(tmp_path) -> None:
    asammdf = pytest.importorskip("asammdf")
    path = tmp_path / "frames.mf4"
    w = can.io.MF4Writer(str(path))
    stamps = []
    for k in range(20):
        t_us = k * 1000  # rig time k ms
        stamps.append(t_us * 1e-6)
        for codec, vals in ((C.encoder, (1, 1, 0.01, 0.02, t_us * 1e-6)),
                            (C.pressure, (1, 1, 1, 2e5, 3e5, 6e5, (t_us >> 8) * 256e-6))):
            w.on_message_received(can.Message(
                timestamp=k * 1e-3, arbitration_id=codec.frame_id, is_extended_id=False,
                data=codec.pack_values(k & 15, *vals), channel=0))
    w.stop()
    out = asammdf.MDF(str(path)).extract_bus_logging({"CAN": [(str(C.path), 0)]})
    names = collections.Counter(ch.name for g in out.groups for ch in g.channels)
    assert [n for n, k in names.items() if k > 1 and n != "time"] == []  # a master per group
    assert list(out.get("Encoder_SampleTime").samples) == pytest.approx(stamps, abs=1e-9)
    assert list(out.get("Encoder_Counter").samples) == [k & 15 for k in range(20)]
    assert "Pressure_SampleTime" in names
