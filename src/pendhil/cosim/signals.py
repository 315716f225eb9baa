"""Any plant FMU whose signals map onto the loop: ``pendhil sim --fmu PATH --map …``.

A map entry ``NAME=VAR[*SCALE][+OFFSET]`` says that pendhil's quantity NAME (SI units, the
names of :data:`.plant.INPUTS` and :data:`.plant.OUTPUTS`) is the FMU's variable VAR as

    NAME = VAR × SCALE + OFFSET          (SCALE 1 and OFFSET 0 when omitted)

for outputs and inputs alike; an input is sent to the FMU as VAR = (NAME − OFFSET)/SCALE.
Example, an FMU in degrees with a valve command in percent of ±5 V::

    --map u=valve_cmd*0.05,theta=pend.phi*0.017453292519943295,F=cyl.force

A name not in the map is looked up under its own name. Required: the input ``u`` and the
six states ``x, x_dot, theta, theta_dot, F, F_dot``; optional: the inputs ``F_dist``,
``tau_dist`` (needed only by a scenario with pulses of that kind) and the outputs
``p_A, p_B, F_fr`` (recorded as NaN when the FMU has none). With both pressures the loop
measures the force as A_p (p_A − p_B), the acting force F_a a rig's two pressure sensors
give (the pendulum FMU's own ``F_a`` output equals it); without them as ``F``. Every mapped
variable must be a Real of the right causality (``input`` for inputs, ``output`` for
outputs): a missing, wrongly typed or wrongly caused variable is a :class:`SignalMapError`
naming it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..fmu import FmuError

#: The loop's inputs and outputs (the order of ``FmuPlant``'s arrays).
LOOP_INPUTS = ("u", "F_dist", "tau_dist")
LOOP_OUTPUTS = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot", "p_A", "p_B", "F_fr")
#: The signals an FMU may lack (inputs never set, outputs recorded as NaN).
OPTIONAL = ("F_dist", "tau_dist", "p_A", "p_B", "F_fr")

_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_ENTRY = re.compile(rf"^(?P<name>\w+)=(?P<var>.+?)(?:\*(?P<scale>{_NUM}))?"
                    rf"(?:(?P<offset>[+-](?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?))?$")


class SignalMapError(FmuError):
    """A ``--map`` entry or the FMU's variable it names cannot be used (named)."""


@dataclass(frozen=True)
class Signal:
    """One loop quantity as an FMU variable: ``loop = fmu × scale + offset``."""

    var: str
    scale: float = 1.0
    offset: float = 0.0

    @property
    def identity(self) -> bool:
        """No conversion (scale 1, offset 0)."""
        return self.scale == 1.0 and self.offset == 0.0


def parse_map(text: str) -> dict[str, Signal]:
    """The entries of a ``--map`` value (comma-separated ``NAME=VAR[*SCALE][+OFFSET]``).

    Raises :class:`SignalMapError` for an unknown NAME, a repeated one, a zero or
    non-finite scale, or an entry that does not parse.
    """
    out: dict[str, Signal] = {}
    for raw in (p.strip() for p in text.split(",")):
        if not raw:
            continue
        m = _ENTRY.match(raw)
        if m is None:
            raise SignalMapError(f"--map entry {raw!r}: expected NAME=VAR[*SCALE][+OFFSET]")
        name = m["name"]
        if name not in LOOP_INPUTS + LOOP_OUTPUTS:
            raise SignalMapError(f"--map entry {raw!r}: {name!r} is not a loop signal "
                                 f"(inputs {', '.join(LOOP_INPUTS)}; outputs "
                                 f"{', '.join(LOOP_OUTPUTS)})")
        if name in out:
            raise SignalMapError(f"--map: {name!r} is mapped twice")
        scale = float(m["scale"]) if m["scale"] else 1.0
        offset = float(m["offset"]) if m["offset"] else 0.0
        if scale == 0.0 or not math.isfinite(scale) or not math.isfinite(offset):
            raise SignalMapError(f"--map entry {raw!r}: the scale must be finite and "
                                 "non-zero, the offset finite")
        out[name] = Signal(m["var"].strip(), scale, offset)
    return out


@dataclass(frozen=True)
class MappedFmu:
    """A plant FMU and how its variables map onto the loop's signals.

    ``signals`` holds every loop signal the FMU provides (identity entries included) after
    :meth:`resolve`; ``missing`` the optional ones it lacks.
    """

    path: Path
    signals: dict[str, Signal] = field(default_factory=dict)
    missing: tuple[str, ...] = ()

    @classmethod
    def resolve(cls, path: str | Path, entries: dict[str, Signal],
                model_description: Any) -> MappedFmu:
        """Check every signal against the FMU's model description (fmpy's object):
        each is a Real variable of the right causality; required ones exist."""
        variables = {v.name: v for v in model_description.modelVariables}
        signals: dict[str, Signal] = {}
        missing: list[str] = []
        fname = Path(path).name
        for name in LOOP_INPUTS + LOOP_OUTPUTS:
            sig = entries.get(name, Signal(name))
            v = variables.get(sig.var)
            if v is None:
                if name in OPTIONAL and name not in entries:
                    missing.append(name)
                    continue
                how = f"mapped to {sig.var!r}" if name in entries else "not mapped (--map)"
                raise SignalMapError(f"the FMU {fname} has no variable {sig.var!r} for the "
                                     f"loop's {name!r} ({how})")
            if v.type != "Real":
                raise SignalMapError(f"the FMU {fname}'s variable {sig.var!r} for {name!r} "
                                     f"is {v.type}: a Real is needed")
            want = "input" if name in LOOP_INPUTS else "output"
            if v.causality != want:
                raise SignalMapError(f"the FMU {fname}'s variable {sig.var!r} for {name!r} "
                                     f"has causality {v.causality!r}: {want!r} is needed")
            signals[name] = sig
        return cls(Path(path), signals, tuple(missing))

    def var(self, name: str) -> str:
        """The FMU variable of loop signal ``name`` (its own name when unmapped)."""
        sig = self.signals.get(name)
        return sig.var if sig is not None else name
