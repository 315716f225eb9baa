"""``pendhil sim --fmu PATH --map …``: any plant FMU whose signals map onto the loop.

The FMU under test is a copy of our plant whose variables are renamed in its
modelDescription.xml (the value references, and so the binary, unchanged): mapped back
onto the loop, every metric equals the run on the original FMU exactly. Scale and offset
are checked on the values that cross the FMI boundary; a missing, wrongly typed or
wrongly caused variable is a named error.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import pytest

from helpers.renamed_fmu import MAP, RENAME, renamed_copy
from pendhil.cli import main
from pendhil.cosim.master import map_fmu
from pendhil.cosim.plant import FmuPlant
from pendhil.cosim.signals import SignalMapError, parse_map


def _sim(*argv: str) -> tuple[int, dict[str, Any] | None, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["sim", "--json", "--no-log", "--no-plot", *argv])
    return rc, (json.loads(out.getvalue()) if rc == 0 else None), err.getvalue()


@pytest.mark.parametrize("scenario", ["default", "friction"])
def test_renamed_plant_mapped_equals_the_original(tmp_path: Path, scenario: str) -> None:
    fmu = renamed_copy(tmp_path, RENAME)
    rc, mapped, _ = _sim("--scenario", scenario, "--fmu", str(fmu), "--map", MAP)
    assert rc == 0
    _, plain, _ = _sim("--scenario", scenario)
    assert mapped == plain


def test_optional_signals_may_be_absent(tmp_path: Path) -> None:
    """No p_B, F_fr, F_dist: recorded as NaN, never set; wire sensors need p_A and p_B, a
    torque pulse needs tau_dist."""
    fmu = renamed_copy(tmp_path, RENAME, drop=("p_B",))
    md_map = map_fmu(fmu, MAP.replace(",F_fr=rail.friction", "").replace(
        ",F_dist=dist.force", ""))
    assert set(md_map.missing) == {"F_dist", "p_B", "F_fr"}
    with FmuPlant(fmu=md_map, start={"theta": 0.01}) as plant:
        plant.set_input(0.1, 0.0, 0.0)
        plant.step(0.001)
        assert plant.last[7] != plant.last[7] and plant.last[8] != plant.last[8]
        assert plant.last[2] == plant.get("theta")
    rc, _, err = _sim("--scenario", "default", "--fmu", str(fmu), "--map", MAP)
    assert rc == 2 and "the FMU Renamed.fmu has no p_B" in err  # wire sensors need both
    (tmp_path / "full").mkdir()
    full = renamed_copy(tmp_path / "full", RENAME)
    rc, _, err = _sim("--scenario", "default", "--fmu", str(full), "--map",
                      MAP.replace(",tau_dist=dist.torque", ""))
    assert rc == 2 and "torque pulse needs the input 'tau_dist'" in err


def test_scale_and_offset_cross_the_boundary(tmp_path: Path) -> None:
    """loop = fmu × scale + offset for outputs; inputs are sent as (loop − offset)/scale."""
    fmu = renamed_copy(tmp_path, RENAME)
    text = MAP.replace("pend.phi", "pend.phi*4+0.5").replace("valve_cmd", "valve_cmd*0.25")
    mf = map_fmu(fmu, text)
    with FmuPlant(fmu=mf, start={"theta": 0.5 + 4 * 0.01}) as plant:
        raw_phi = plant.get("theta")  # the slow path reads the FMU's own value
        assert raw_phi == (0.5 + 4 * 0.01 - 0.5) / 4
        assert plant.last[2] == raw_phi * 4 + 0.5
        plant.set_input(0.3, 0.0, 0.0)
        plant.step(0.001)
        sent = plant._slave.getReal([plant._var("u").valueReference])[0]
        assert sent == 0.3 / 0.25
        assert plant.last[2] == plant.get("theta") * 4 + 0.5


@pytest.mark.parametrize(("mapping", "message"), [
    ("theta=pend.nope", "has no variable 'pend.nope' for the loop's 'theta'"),
    ("theta=friction", "'friction' for 'theta' is Integer: a Real is needed"),
    ("u=m_s", "'m_s' for 'u' has causality 'parameter': 'input' is needed"),
    ("x=u", "'u' for 'x' has causality 'input': 'output' is needed"),
    ("phi=theta", "'phi' is not a loop signal"),
    ("theta", "expected NAME=VAR[*SCALE][+OFFSET]"),
    ("theta=theta*0", "the scale must be finite and non-zero"),
    ("x=x,x=x", "'x' is mapped twice"),
])
def test_map_errors_are_named(mapping: str, message: str) -> None:
    rc, _, err = _sim("--scenario", "default", "--map", mapping)
    assert rc == 2
    assert message in err and "pendhil: error:" in err


def test_unmapped_renamed_variable_is_named(tmp_path: Path) -> None:
    fmu = renamed_copy(tmp_path, RENAME)
    with pytest.raises(SignalMapError, match=r"no variable 'theta' for the loop's 'theta' "
                       r"\(not mapped"):
        map_fmu(fmu, MAP.replace(",theta=pend.phi", ""))


def test_parse_map_numbers() -> None:
    m = parse_map("theta=a.b[2]*1.5e-3-2.5E+1, u=v*-2")
    assert (m["theta"].var, m["theta"].scale, m["theta"].offset) == ("a.b[2]", 1.5e-3, -25.0)
    assert (m["u"].var, m["u"].scale, m["u"].offset) == ("v", -2.0, 0.0)
