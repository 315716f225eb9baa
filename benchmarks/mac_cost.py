"""What the authenticated valve commands cost per frame on this host (pendhil.can.secoc).

* ``sign_us``: the controller's side of one ValveCmd — :meth:`CommandSigner.sign` (AES-128-
  CMAC over the 13 authenticated bytes, truncated to 4, then the E2E CRC over the frame);
* ``verify_us``: the rig's side — :meth:`CommandVerifier.verify` of the frame that is next
  in line (one CMAC; a frame after 16–31 lost ones costs two);
* ``verify_forged_us``: a forged frame (both candidates tried, both fail: two CMACs);
* ``cmac_us``: one bare CMAC of 13 bytes (`cryptography`, the keyed state copied);
* ``pack_us``: the frame's encoding without the MAC (the codec, E2E CRC included), for
  scale — it comes on top of ``sign_us`` in the controller's cycle.

    .venv/bin/python benchmarks/mac_cost.py [--n 20000] [--repeat 7] [--json]

Each figure is the median over ``--repeat`` runs of ``--n`` calls, µs per call. The
per-cycle budget at 1 kHz is 1000 µs: the controller signs one frame per cycle, the rig
verifies one (drivers/README.md, "Authenticated commands", has the microcontroller's
figures next to these).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from typing import Any

from _timing import per_call_us


def measure(n: int, repeat: int) -> dict[str, Any]:
    from pendhil.can.contract import load_contract
    from pendhil.can.secoc import (
        CommandSigner,
        CommandVerifier,
        Mac,
        load_key,
        published_key_file,
    )

    c = load_contract()
    v = c.valve
    key = load_key(published_key_file())
    signer = CommandSigner(key, v, c.sync)
    verifier = CommandVerifier(key, v, c.sync)
    verifier.sync(signer.sync(0))
    pack = v.pack_values

    total = n * repeat + 1
    raw = iter([pack(k & 15, 1, 0, 5.5, 0) for k in range(total)])  # encoded in advance

    def sign() -> bytearray:
        return signer.sign(next(raw))

    # frames for the verifier, signed in advance (one per call, in order)
    sign_us = per_call_us(sign, n, repeat)
    signer2 = CommandSigner(key, v, c.sync)
    verifier.sync(signer2.sync(0))
    frames = [signer2.sign(pack(k & 15, 1, 0, 5.5, 0)) for k in range(total)]
    it = iter(frames)

    def verify() -> None:
        if verifier.verify(next(it)) is not None:
            raise RuntimeError("a genuine frame failed to verify")

    bad = bytearray(frames[-1])
    bad[4] ^= 0xFF
    forged_verifier = CommandVerifier(key, v, c.sync)
    forged_verifier.sync(CommandSigner(key, v, c.sync).sync(0))

    def verify_forged() -> None:
        forged_verifier.verify(bad)

    mac = Mac(key)
    msg = bytes(13)
    out = {
        "pack_us": per_call_us(lambda: pack(3, 1, 0, 5.5, 0), n, repeat),
        "sign_us": sign_us,
        "verify_us": per_call_us(verify, n, repeat),
        "verify_forged_us": per_call_us(verify_forged, n, repeat),
        "cmac_us": per_call_us(lambda: mac.tag(msg), n, repeat),
    }
    out["sign_plus_verify_us"] = out["sign_us"] + out["verify_us"]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="calls per run")
    ap.add_argument("--repeat", type=int, default=7, help="runs; the median is reported")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    import cryptography

    res = measure(a.n, a.repeat)
    meta = {"python": platform.python_version(), "cryptography": cryptography.__version__,
            "machine": platform.machine(), "load": os.getloadavg()[0], "n": a.n,
            "repeat": a.repeat}
    if a.json:
        print(json.dumps({**res, **meta}, indent=2))
        return 0
    print(f"MAC cost per ValveCmd (median of {a.repeat} x {a.n}; python "
          f"{meta['python']}, cryptography {meta['cryptography']}, load {meta['load']:.2f})")
    for k, text in (("pack_us", "encode (codec, no MAC)"),
                    ("cmac_us", "one AES-128-CMAC, 13 bytes"),
                    ("sign_us", "sign (CMAC + E2E CRC)"),
                    ("verify_us", "verify, frame next in line"),
                    ("verify_forged_us", "verify, forged frame (2 CMACs)"),
                    ("sign_plus_verify_us", "sign + verify")):
        print(f"  {text:32s} {res[k]:7.2f} µs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
