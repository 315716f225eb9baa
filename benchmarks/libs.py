"""Why pendhil hand-writes four parts a library already has: each against that library.

* codec: ``FrameCodec.pack_values`` / ``decode`` (one generated struct expression, E2E CRC
  included in the pack) vs cantools' ``Message.encode`` / ``decode`` (no CRC) of the
  ``Encoder`` frame;
* CRC: ``pendhil.can.e2e.profile2_crc`` vs ``cantools.autosar.compute_profile2_crc`` and
  crccheck's ``Crc8Autosar`` (same polynomial; over the same bytes + data ID);
* writer: ``pendhil.log.Recorder`` (tick writer, in-process thread writer) vs mcap's own
  ``mcap.writer.Writer`` (payloads packed with ``struct``, zstd chunks), the same
  ``--ticks`` ticks of 4 topics;
* reader: ``open_session(...).topic("plant")["theta"]`` vs mcap's ``make_reader`` iterating
  the same file's ``/plant/state`` messages and unpacking θ with ``struct``.

    .venv/bin/python benchmarks/libs.py [--repeat 5] [--ticks 20000] [--json]

Each figure is the median of ``--repeat`` runs in this one process (µs per call for the
codec and CRC, s per session for writer and reader). Timing only: the tests check that
the parts agree with these libraries.
"""

from __future__ import annotations

import argparse
import json
import statistics
import struct
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _timing import per_call_us


def _seconds(fn: Callable[[], Any], repeat: int) -> float:
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def codec_and_crc(repeat: int, n: int = 20000) -> dict[str, float]:
    import cantools
    from cantools.autosar.end_to_end import compute_profile2_crc
    from crccheck.crc import Crc8Autosar

    from pendhil.can.contract import dbc_path, load_contract
    from pendhil.can.e2e import profile2_crc

    codec = load_contract().encoder
    msg = cantools.database.load_file(str(dbc_path())).get_message_by_name("Encoder")
    values = {s.name: 0 for s in msg.signals}
    values.update(Position=0.0123, Angle=0.01, PositionValid=1, AngleValid=1,
                  Encoder_SampleTime=0.001234)
    after = [values[s.name] for s in msg.signals][2:]  # the signals after CRC, Counter
    data = bytes(codec.pack_values(3, *after))
    return {
        "codec_encode_us": per_call_us(lambda: codec.pack_values(3, *after), n, repeat),
        "cantools_encode_us": per_call_us(lambda: msg.encode(values), n, repeat),
        "codec_decode_us": per_call_us(lambda: codec.decode(data), n, repeat),
        "cantools_decode_us": per_call_us(lambda: msg.decode(data), n, repeat),
        "crc_us": per_call_us(lambda: profile2_crc(data, 0x23), n, repeat),
        "cantools_crc_us": per_call_us(lambda: compute_profile2_crc(data, 0x23), n, repeat),
        "crccheck_crc_us": per_call_us(lambda: Crc8Autosar.calc(data[1:] + b"\x23"), n,
                                        repeat),
    }


def _ours(d: Path, ticks: int) -> Path:
    from pendhil.log import Recorder

    with Recorder.create(d, scenario="bench", writer="thread") as rec:
        w = rec.tick_writer("plant", "measurement", "estimate", "controller")
        plant = (0.0,) * 9
        for k in range(ticks):
            t = k * 1e-3
            w(t, plant, t, 0.0, 0.0, 0.0, True, (0.0,) * 6, 0.0, 0.0, 0.0, 0)
    (path,) = d.glob("*.mcap")
    return path


def _theirs(path: Path, ticks: int) -> None:
    from mcap.writer import CompressionType, Writer

    from pendhil.log.topics import CDR_HEADER, TOPIC_BY_KEY

    specs = [TOPIC_BY_KEY[k] for k in ("plant", "measurement", "estimate", "controller")]
    with path.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="", library="bench")
        chans = []
        for s in specs:
            sid = w.register_schema(s.schema_name, "ros2msg", s.ros2msg.encode())
            chans.append((w.register_channel(s.topic, "cdr", sid),
                          struct.Struct("<" + s.struct_fmt), len(s.fields)))
        for k in range(ticks):
            lt = 1_700_000_000_000_000_000 + k * 1_000_000
            t = k * 1e-3
            for cid, st, nf in chans:
                vals = [t] + [0] * (nf - 1)
                w.add_message(cid, lt, CDR_HEADER + st.pack(*vals), lt)
        w.finish()


def writer_and_reader(repeat: int, ticks: int) -> dict[str, float]:
    from mcap.reader import make_reader

    from pendhil.log import open_session

    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        k = iter(range(10_000))
        out["our_writer_s"] = _seconds(lambda: _ours(base / f"o{next(k)}", ticks), repeat)
        theirs = base / "theirs.mcap"
        out["mcap_writer_s"] = _seconds(lambda: _theirs(theirs, ticks), repeat)
        ours = _ours(base / "read", ticks)

        def read_ours() -> np.ndarray:
            return open_session(ours).topic("plant")["theta"]

        def read_mcap() -> np.ndarray:
            with ours.open("rb") as fh:
                r = make_reader(fh)
                vals = [struct.unpack_from("<d", m.data, 4 + 24)[0]
                        for _s, _c, m in r.iter_messages(topics=["/plant/state"])]
            return np.array(vals)

        assert np.array_equal(read_ours(), read_mcap())
        out["our_reader_s"] = _seconds(read_ours, repeat)
        out["mcap_reader_s"] = _seconds(read_mcap, repeat)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--ticks", type=int, default=20000, help="ticks per session (1 kHz)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    doc: dict[str, Any] = {"repeat": a.repeat, "ticks": a.ticks}
    doc.update(codec_and_crc(a.repeat))
    doc.update(writer_and_reader(a.repeat, a.ticks))
    if a.json:
        print(json.dumps(doc, indent=2))
    else:
        for key, v in doc.items():
            print(f"{key:<22} {v:.4g}" if isinstance(v, float) else f"{key:<22} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
