"""An external rig's lifecycle as the controller sees it: what it finds at the start, the
reset handshake, and the end of a run (drivers/README.md, "The rig's lifecycle").

* **Start** (:func:`prepare_external_rig`): the controller first listens for the rig's
  heartbeat (up to :data:`STATUS_WAIT` s). A rig in SAFE needs the arming run (the first
  ``ARM_FRAMES − 1`` commands are not applied, and :meth:`ControllerNode.applied` says so). A rig
  in FAULT gets the reset handshake (:meth:`ControllerNode.restart`: a new freshness epoch, 3 SAFE
  frames, the FaultReset edge) when that is safe by default — the only latched fault is
  ``CmdTimeout`` (the previous controller went away; the valve is neutral, nothing on the
  rig is wrong) — or when the user asked with ``--reset-rig``; any other latched fault
  (over-pressure, a sensor, an authentication failure or a second sender: a person should
  look first) ends the start with a named error. After the handshake the rig must report
  SAFE, else the start fails too.
* **End**: the runner sends SAFE when the session closes (:meth:`HilRunner.close`), so
  the rig is left SAFE, valve neutral — not ACTIVE until its command timeout latches a
  FAULT. The node's command timeout latches only while it obeys ENABLE commands (a
  controller that said SAFE and left is no fault).
* **A dead rig**: the watchdog's ``status-timeout`` ends a run against an external rig at
  once (:data:`RIG_SILENT`), instead of running on in the safe state to the duration.
"""

from __future__ import annotations

import time

from ..can.contract import STATE_FAULT, STATE_SAFE
from ..can.controller_node import ControllerNode, RigStatus
from ..errors import PendhilError

#: How long (s) the controller listens for the rig's heartbeat before its first command.
STATUS_WAIT = 0.25
#: Latched faults the reset handshake clears without ``--reset-rig``.
RESET_BY_DEFAULT = frozenset({"CmdTimeout"})
#: Fault bits that are conditions of the moment, not latched (never a reason to refuse).
CONDITIONS = frozenset({"EndStopNeg", "EndStopPos", "CmdE2EError"})
#: The ``ended`` reason of a run against an external rig that went silent.
RIG_SILENT = "rig-silent"


class RigStateError(PendhilError):
    """The external rig is in a state the controller may not start from."""


def await_status(rig: ControllerNode, wait: float, *, confirmed: bool = True) -> RigStatus | None:
    """Poll the bus until a RigStatus arrived (``confirmed``: two consecutive ones, or
    one that reports no fault) or ``wait`` s passed; the newest status or None."""
    deadline = time.perf_counter() + wait
    while True:
        rig.poll()
        st = rig.status()
        if st is not None and (not confirmed or st.state != STATE_FAULT or
                               rig.listener.status_run >= 2):
            return st
        if time.perf_counter() >= deadline:
            return st
        time.sleep(0.002)


def prepare_external_rig(rig: ControllerNode, *, reset: bool,
                         wait: float = STATUS_WAIT) -> str | None:
    """What the controller does before its first command to an external rig (module
    doc); returns a sentence for the session's events (None: nothing to say — no
    heartbeat yet, the status timeout will tell). Raises :class:`RigStateError`."""
    st = await_status(rig, wait)
    if st is None:
        return None
    if st.state == STATE_SAFE:
        rig.expect_arming()
        return "the rig is SAFE: it obeys ENABLE from the arming run's 3rd frame on"
    if st.state != STATE_FAULT:
        return None
    latched = sorted(set(st.faults) - CONDITIONS)
    if not reset and not set(latched) <= RESET_BY_DEFAULT:
        raise RigStateError(
            f"the rig is in FAULT ({', '.join(latched) or 'state FAULT'}): the reset "
            "handshake clears only CmdTimeout by default; check the rig (pressures, "
            "sensors, who else is on the bus), then run again with --reset-rig")
    rig.restart()
    after = await_status(rig, wait, confirmed=False)
    if after is None or after.state != STATE_SAFE:
        state = "no status" if after is None else f"state {after.state}"
        raise RigStateError(f"the rig did not clear its FAULT ({', '.join(latched)}) after "
                            f"the reset handshake ({state}); check the rig and its key")
    rig.expect_arming()
    return (f"the rig was in FAULT ({', '.join(latched) or 'state FAULT'}); reset handshake "
            "sent (FreshnessSync, 3 SAFE, FaultReset): SAFE")
