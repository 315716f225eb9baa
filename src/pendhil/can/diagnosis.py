"""The controller node's diagnostics in words: why a measurement is stale, how old the
heartbeat is, what an unconfirmed rig status said (the text of a watchdog trip).

Every sentence here is built from evidence, not from a single frame: a frame is said to
have been *held back on the way* only when :data:`~pendhil.can.listener.CONFIRM_FRAMES`
frames of its ID in a row arrived late by their SampleTime, else the text says
"unconfirmed"; a RigStatus fault that only one frame reported is described as such
(:func:`unconfirmed_status`), never as what the rig reports.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .e2e import FrameClass
from .listener import CONFIRM_FRAMES, SAFETY_FAULTS

if TYPE_CHECKING:
    from .controller_node import ControllerNode


def staleness(rig: ControllerNode) -> str:
    """Why the measurement is (or is not) stale: the age of each sensor sample at the
    last :meth:`ControllerNode.read` against ``max_age``, whether a frame was held back on the way
    (confirmed or not), and the last frame rejected per sensor frame."""
    now = rig.clock()
    parts = []
    names = (("encoder", rig.contract.encoder.frame_id),
             ("pressure", rig.contract.pressure.frame_id))
    for (name, fid), age in zip(names, rig.decoder.sample_ages, strict=True):
        slot = rig.listener.slots[fid]
        if slot is None:
            parts.append(f"no valid {name} frame yet")
            continue
        txt = f"{name} sample {age * 1e3:.1f} ms old"
        waited = now - slot.t_rx
        if age - waited > 2e-4:
            if slot.late_run >= CONFIRM_FRAMES:
                txt += f" (arrived {waited * 1e3:.1f} ms ago: held back on the way)"
            else:
                txt += (f" (arrived {waited * 1e3:.1f} ms ago; its SampleTime says held "
                        f"back on the way — unconfirmed: {slot.late_run} late frame, "
                        f"{CONFIRM_FRAMES} needed)")
        txt += sensor_flags(rig, name, slot.values)
        rej = rig.listener.last_rejected.get(fid)
        if rej is not None and now - rej[0] < 0.01:
            txt += (f", last frame rejected as {FrameClass(rej[1]).name.lower()} "
                    f"{(now - rej[0]) * 1e3:.1f} ms ago")
        parts.append(txt)
    return "; ".join(parts) + f" (limit {rig.decoder.max_age * 1e3:.1f} ms)"


def sensor_flags(rig: ControllerNode, name: str, values: tuple[float, ...]) -> str:
    """What in a sensor sample itself makes it invalid ('' when nothing): a valid bit the
    rig cleared, or a saturated encoder position."""
    c = rig.contract
    ix, ip = rig.decoder.sensor_index
    codec, bits = (c.encoder, ix[2:]) if name == "encoder" else (c.pressure, ip[2:])
    out = [f"{codec.names[i]} = 0" for i in bits if values[i] != 1.0]
    if name == "encoder":
        x = values[ix[0]]
        lo, hi = rig.decoder.x_valid
        if not lo < x < hi:
            r_lo, r_hi = c.signal_range("encoder", "Position")
            out.append(f"position {x:+.5f} m at the end of the encoder's range "
                       f"{r_lo:g} … {r_hi:g} m (saturated: not a measurement)")
    return "".join(f", {t}" for t in out)


def status_staleness(rig: ControllerNode) -> str:
    """How long ago the last rig status frame (the heartbeat) arrived against
    ``status_max_age`` (the text of a ``status-timeout`` trip)."""
    st = rig.status()
    now = rig.clock()
    limit = f"(timeout {rig.status_max_age * 1e3:.1f} ms)"
    if st is None:
        return (f"no RigStatus frame in the {(now - rig.t_start) * 1e3:.1f} ms since "
                f"the start {limit}")
    return f"last RigStatus frame {(now - st.t_rx) * 1e3:.1f} ms ago {limit}"


def unconfirmed_status(rig: ControllerNode) -> str | None:
    """A fault that the newest RigStatus reports but fewer than CONFIRM_FRAMES status
    frames in a row confirmed, in words ("unconfirmed: …"); None when there is none
    (no fault, or confirmed: then :meth:`ControllerNode.rig_fault` returns it)."""
    st = rig.status()
    run = rig.listener.status_run
    if st is None or run == 0 or run >= CONFIRM_FRAMES:
        return None
    bad = [f for f in st.faults if f in SAFETY_FAULTS] or ["state FAULT"]
    return (f"one RigStatus frame (t = {st.t_rx:.3f} s) says {'+'.join(bad)} — "
            f"unconfirmed: {run} of {CONFIRM_FRAMES} consecutive status frames")
