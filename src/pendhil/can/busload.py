"""Bus load of the frame set in the DBC at a bit rate (``pendhil hil --check``).

Classical CAN, 11-bit identifiers. A data frame of n bytes has 47 + 8n bits (SOF, ID, RTR,
IDE, r0, DLC, data, CRC, delimiters, ACK, EOF, 3 bits interframe space). Bit stuffing
inserts one bit after five equal bits in SOF … CRC (34 + 8n bits); the worst case is
⌊(34 + 8n − 1)/4⌋ stuff bits (Davis, Burns, Bril & Lukkien 2007, eq. 3), so a
worst-case 8-byte frame is 135 bits, a 4-byte one 95.
"""

from __future__ import annotations

from dataclasses import dataclass

from .contract import WireContract, load_contract

#: The usual design guideline for the busy share of a CAN bus.
GUIDELINE = 0.70


def frame_bits(n: int, *, worst_case: bool = False) -> int:
    """Bits on the wire of one standard-ID data frame with n data bytes (incl. 3 bits IFS)."""
    if not 0 <= n <= 8:
        raise ValueError(f"classical CAN frames carry 0..8 bytes, got {n}")
    bits = 47 + 8 * n
    if worst_case:
        bits += (34 + 8 * n - 1) // 4
    return bits


@dataclass(frozen=True)
class FrameLoad:
    name: str
    frame_id: int
    dlc: int
    cycle_ms: float
    bits: int
    bits_worst: int
    load: float  # fraction of the bus, nominal
    load_worst: float


def bus_load(bitrate: int, contract: WireContract | None = None) -> dict[str, object]:
    """Per-frame and total load (fractions of the bus) at ``bitrate`` bit/s for the DBC's
    frames at their ``GenMsgCycleTime``; ``ok`` when the worst case stays within 70 %."""
    c = contract or load_contract()
    rows = []
    for codec in c.frames.values():
        b, bw = frame_bits(codec.length), frame_bits(codec.length, worst_case=True)
        per_s = 1.0 / codec.cycle_time
        rows.append(FrameLoad(codec.name, codec.frame_id, codec.length,
                              codec.cycle_time * 1e3, b, bw, b * per_s / bitrate,
                              bw * per_s / bitrate))
    total = sum(r.load for r in rows)
    worst = sum(r.load_worst for r in rows)
    return {"bitrate": bitrate, "frames": rows, "load": total, "load_worst": worst,
            "guideline": GUIDELINE, "ok": worst <= GUIDELINE}


def format_bus_load(report: dict[str, object]) -> str:
    """The bus load report as a small text table."""
    lines = [f"bus load at {int(report['bitrate']) / 1e3:g} kbit/s "  # type: ignore[call-overload]
             "(classical CAN, 11-bit IDs; worst case with bit stuffing)",
             f"{'frame':<10} {'id':>6} {'dlc':>3} {'cycle':>8} {'bits':>5} {'worst':>5} "
             f"{'load':>7} {'worst':>7}"]
    for r in report["frames"]:  # type: ignore[attr-defined]
        lines.append(f"{r.name:<10} {r.frame_id:#6x} {r.dlc:>3} {r.cycle_ms:>6g}ms "
                     f"{r.bits:>5} {r.bits_worst:>5} {100 * r.load:>6.2f}% "
                     f"{100 * r.load_worst:>6.2f}%")
    verdict = "within" if report["ok"] else "EXCEEDS"
    lines.append(f"{'total':<40} {100 * float(report['load']):>6.2f}% "  # type: ignore[arg-type]
                 f"{100 * float(report['load_worst']):>6.2f}%  ({verdict} the "  # type: ignore[arg-type]
                 f"{100 * GUIDELINE:.0f} % guideline)")
    return "\n".join(lines)
