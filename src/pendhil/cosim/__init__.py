"""Co-simulation with the plant FMU: the FMU plant, the FMU rig, one run
(:mod:`.session`), every run of a scenario (:mod:`.master`).

``FmuPlant`` (fmpy loads, the fast ctypes path steps) is also what the CAN VirtualRig
drives. fmpy is imported only when a plant is created.
"""

from ..fmu import FmuError
from .plant import INPUTS, OUTPUTS, STATES, FmuPlant

__all__ = ["INPUTS", "OUTPUTS", "STATES", "FmuError", "FmuPlant"]
