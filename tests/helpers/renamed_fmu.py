"""A copy of our plant FMU with its variables renamed in modelDescription.xml (value
references and binary unchanged): the "foreign" plant of the ``--fmu/--map`` tests, and
the map that puts its signals back onto the loop."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

from pendhil.fmu import fmu_path

RENAME = {"x": "cart.s", "x_dot": "cart.v", "theta": "pend.phi", "theta_dot": "pend.omega",
          "F": "cyl.force", "F_dot": "cyl.dforce", "u": "valve_cmd", "F_dist": "dist.force",
          "tau_dist": "dist.torque", "p_A": "chamber.pA", "F_fr": "rail.friction"}
MAP = ",".join(f"{k}={v}" for k, v in RENAME.items())


def renamed_copy(dst: Path, rename: dict[str, str], drop: tuple[str, ...] = ()) -> Path:
    """A copy of the plant FMU with its variables renamed (``drop``: renamed out of the
    loop's reach, ``unused.NAME``)."""
    out = dst / "Renamed.fmu"
    with zipfile.ZipFile(fmu_path()) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for old, new in {**rename, **{d: f"unused.{d}" for d in drop}}.items():
                    text, n = re.subn(f'name="{re.escape(old)}"', f'name="{new}"', text)
                    assert n == 1, old
                data = text.encode()
            zout.writestr(item, data)
    return out
