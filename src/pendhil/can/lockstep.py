"""Lock-step across processes: the controller waits for exactly the rig's frames of the
cycle it is about to run, whatever the bus latency.

In lock-step the rig node (``pendhil rig --lockstep``) steps its plant once per valve
command it receives and answers with that cycle's frames; the controller's cycle k needs
the rig's frames of rig cycle k — the Encoder whose ``SampleTime`` is k·ts (µs mod 65536),
the Pressure frame sent after it, and on a cycle where one is due the RigStatus after it
(sending order: Encoder, Pressure, RigStatus). :func:`await_rig_cycle` waits for those
(blocking receives only, never a spin), so a run between two processes over SocketCAN or
a websocket bridge gives the same numbers as the in-process one. A rig that sends an older
copy of a sample first (it repeats its power-up sample until the first command) is not
mistaken for the one awaited: the Encoder is matched by its stamp.

A wait that times out means the rig went silent: the cycle runs on what arrived (the
watchdog sees stale data and goes safe), and later waits are short (one cycle) until the
awaited frame arrives again — a dead rig costs one long wait, not one per cycle.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import can

if TYPE_CHECKING:
    from .contract import WireContract
    from .listener import RigListener

def cycle_stamp_us(k: int, ts: float, wrap: int) -> int:
    """The Encoder ``SampleTime`` (µs mod ``wrap``: the contract's
    :attr:`~.contract.WireContract.stamp_wrap_counts`, 65536) of the rig's cycle ``k`` at
    period ``ts`` (s): what the rig puts on its sample at rig time k·ts."""
    return round(k * ts * 1e6) % wrap


def await_rig_cycle(bus: can.BusABC, listener: RigListener, contract: WireContract,
                    stamp_us: int, want_status: bool, timeout: float) -> bool:
    """Hand every frame received on ``bus`` to ``listener`` until the Encoder stamped
    ``stamp_us``, a Pressure frame after it and (``want_status``) a RigStatus after it
    have arrived, or ``timeout`` s passed; then take what else is queued. Returns True
    when all arrived (False: the rig is silent or late beyond ``timeout``)."""
    lst = listener
    recv = bus.recv
    c = contract
    enc_id, pres_id, stat_id = c.encoder.frame_id, c.pressure.frame_id, c.status.frame_id
    i_stamp = c.encoder.roles["stamp"]
    unpack = c.encoder.unpack_raw
    n_enc = c.encoder.length
    need_enc, need_pres, need_stat = True, True, want_status
    deadline = time.perf_counter() + timeout
    complete = False
    for _ in range(100_000):  # bounded
        wait = 0.0 if complete else max(0.0, deadline - time.perf_counter())
        try:
            msg = recv(wait)
        except can.CanError as exc:
            lst.on_error(exc)
            break
        if msg is None:
            if complete or wait <= 0.0:
                break
            continue
        lst.on_message_received(msg)
        i = msg.arbitration_id
        if need_enc:
            if (i == enc_id and len(msg.data) == n_enc and not msg.is_extended_id
                    and unpack(msg.data)[i_stamp] == stamp_us):
                need_enc = False
        elif i == pres_id:
            need_pres = False
        elif i == stat_id:
            need_stat = False
        complete = complete or not (need_enc or need_pres or need_stat)
    return complete
