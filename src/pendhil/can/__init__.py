"""The CAN driver layer: wire contract (DBC), fast codec, E2E, the controller node, the
virtual rig, faults.

The controller's side is :class:`~pendhil.can.controller_node.ControllerNode` (a
``loop.Rig`` over any ``can.BusABC``; ``CanRig`` is its deprecated old name); the rig
side in simulation is :class:`~pendhil.can.virtual_rig.VirtualRig`
(the plant FMU behind the bus). The bus interface is configuration only: a profile from
``drivers/profiles/`` (:mod:`pendhil.can.profiles`).
"""

from .codec import DbcLayoutError, FrameCodec
from .contract import VALVE_NEUTRAL, WireContract, load_contract
from .controller_node import CanRig, ControllerNode
from .e2e import FrameClass
from .faults import Fault, FaultBus
from .profiles import BusProfile, ProfileError, load_profile
from .virtual_rig import VirtualRig

__all__ = ["VALVE_NEUTRAL", "BusProfile", "CanRig", "ControllerNode", "DbcLayoutError",
           "Fault", "FaultBus",
           "FrameClass", "FrameCodec", "ProfileError", "VirtualRig", "WireContract",
           "load_contract", "load_profile"]
