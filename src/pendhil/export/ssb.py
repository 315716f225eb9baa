"""The loop's signals in an SSP 1.0 archive: their units, what each is, and the signal
dictionary (SSB) that declares them (``resources/signals.ssb``). Used by
:mod:`pendhil.export.ssp`, which writes the system structure around them."""

from __future__ import annotations

import xml.etree.ElementTree as ET

SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSB = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
#: the plant's six states (eq. 22), as its outputs and the full-state controller's inputs
STATES = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")
#: the schedule's outputs, each into the plant's input of the same name
DISTURBANCES = ("F_dist", "tau_dist")
#: the unit of every signal the archives connect (SI; SSP unit names)
UNITS = {**dict(zip(STATES, ("m", "m/s", "rad", "rad/s", "N", "N/s"), strict=True)),
         "u": "V", "F_a": "N", "p_A": "Pa", "p_B": "Pa", "F_dist": "N", "tau_dist": "N.m"}


def xml_bytes(root: ET.Element) -> bytes:
    """The document of ``root``, UTF-8 with its XML declaration."""
    data: bytes = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    return data


#: the signal dictionary of the archive, ``resources/signals.ssb``
SIGNALS_FILE = "resources/signals.ssb"
#: what each signal of the loop is (the dictionary's descriptions; units in UNITS)
SIGNALS = {
    "u": "valve command relative to its neutral, V (controller output, plant input)",
    "x": "slider position from mid-stroke, +x, m", "x_dot": "slider velocity, m/s",
    "theta": "pendulum angle from the upright, positive leaning towards +x, rad",
    "theta_dot": "pendulum angular velocity, rad/s", "F": "actuator force state, N",
    "F_dot": "actuator force rate, N/s",
    "F_a": "force the cylinder exerts on the slider, A_p (p_A - p_B), N",
    "p_A": "chamber A pressure, absolute, Pa", "p_B": "chamber B pressure, absolute, Pa",
    "F_dist": "disturbance force on the slider, +x, N",
    "tau_dist": "disturbance torque on the pendulum, +theta, N.m",
}
BASE_UNITS = (("m", {"m": "1"}), ("m/s", {"m": "1", "s": "-1"}),
               ("rad", {"rad": "1"}), ("rad/s", {"rad": "1", "s": "-1"}),
               ("N", {"kg": "1", "m": "1", "s": "-2"}),
               ("N/s", {"kg": "1", "m": "1", "s": "-3"}),
               ("N.m", {"kg": "1", "m": "2", "s": "-2"}),
               ("Pa", {"kg": "1", "m": "-1", "s": "-2"}),
               ("V", {"kg": "1", "m": "2", "s": "-3", "A": "-1"}))


def unit_definitions(parent: ET.Element, tag: str, used: set[str]) -> None:
    units = ET.SubElement(parent, tag)
    for unit, base in BASE_UNITS:
        if unit in used:
            u = ET.SubElement(units, f"{{{SSC}}}Unit", name=unit)
            ET.SubElement(u, f"{{{SSC}}}BaseUnit", base)


def signal_dictionary(names: list[str]) -> bytes:
    """An SSP 1.0 signal dictionary (SSB) of the loop's signals ``names``: each with its
    unit and what it is (:data:`SIGNALS`). fmpy, libcosim 0.0.6 and Ecos 0.7.2 run an
    SSD that declares it (measured)."""
    root = ET.Element(f"{{{SSB}}}SignalDictionary", version="1.0")
    for name in names:
        e = ET.SubElement(root, f"{{{SSB}}}DictionaryEntry", name=name,
                          description=SIGNALS[name])
        ET.SubElement(e, f"{{{SSC}}}Real", unit=UNITS[name])
    unit_definitions(root, f"{{{SSB}}}Units", {UNITS[n] for n in names})
    return xml_bytes(root)


def loop_signals(fed_back: tuple[tuple[str, str], ...], *, disturbance: bool) -> list[str]:
    """The signals the system connects, for :func:`signal_dictionary`."""
    names = ["u", *(o for o, _ in fed_back), *(DISTURBANCES if disturbance else ())]
    return [n for n in SIGNALS if n in names]
