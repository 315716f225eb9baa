"""Co-simulation with the plant FMU: the FMU plant, the FMU rig, scenarios, the master.

``FmuPlant`` (fmpy loads, the fast ctypes path steps) is also what the CAN VirtualRig
drives. fmpy is imported only when a plant is created.
"""

from .plant import INPUTS, OUTPUTS, STATES, FmuError, FmuPlant

__all__ = ["INPUTS", "OUTPUTS", "STATES", "FmuError", "FmuPlant"]
