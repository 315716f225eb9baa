"""The CAN driver layer: wire contract (DBC), fast codec, E2E, the controller node, the
virtual rig, faults.

The controller's side is :class:`~pendhil.can.controller_node.ControllerNode` (a
``loop.Rig`` over any ``can.BusABC``; ``CanRig`` is its deprecated old name); the rig
side in simulation is :class:`~pendhil.can.virtual_rig.VirtualRig`
(the plant FMU behind the bus). The bus interface is configuration only: a profile from
``drivers/profiles/`` (:mod:`pendhil.can.profiles`).

The names below are imported on first use (PEP 562): importing a submodule such as
:mod:`pendhil.can.contract` does not pull in python-can (≈ 0.4 s with its MF4 reader's
pandas/polars) for a simulation that only needs the DBC's signal scales.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .codec import DbcLayoutError, FrameCodec
    from .contract import VALVE_NEUTRAL, WireContract, load_contract
    from .controller_node import CanRig, ControllerNode
    from .e2e import FrameClass
    from .faults import Fault, FaultBus
    from .profiles import BusProfile, ProfileError, load_profile
    from .virtual_rig import VirtualRig

#: public name → the submodule that defines it
_WHERE = {"DbcLayoutError": "codec", "FrameCodec": "codec", "VALVE_NEUTRAL": "contract",
          "WireContract": "contract", "load_contract": "contract", "FrameClass": "e2e",
          "Fault": "faults", "FaultBus": "faults", "BusProfile": "profiles",
          "ProfileError": "profiles", "load_profile": "profiles",
          "CanRig": "controller_node", "ControllerNode": "controller_node",
          "VirtualRig": "virtual_rig"}

__all__ = ["VALVE_NEUTRAL", "BusProfile", "CanRig", "ControllerNode", "DbcLayoutError",
           "Fault", "FaultBus",
           "FrameClass", "FrameCodec", "ProfileError", "VirtualRig", "WireContract",
           "load_contract", "load_profile"]


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{where}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
