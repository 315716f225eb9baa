"""The command-line dispatcher itself."""

import json

import numpy as np

from pendhil.cli import main


def test_pole_list_with_leading_minus_as_the_issue_writes_it(capsys):
    # argparse alone rejects "--poles -3+2j,…" (it looks like an option)
    rc = main(["design", "--plant", "pendulum", "--poles",
               "-3+2j,-3-2j,-1+1.5j,-1-1.5j,-5,-5,-20", "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    def order(z: complex) -> tuple[float, float]:
        return (z.real, z.imag)

    got = sorted((complex(re, im) for re, im in doc["poles_requested"]), key=order)
    want = sorted([-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5, -20], key=order)
    assert np.allclose(got, want)


def test_no_command_prints_help_and_fails(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_unknown_value_is_a_usage_error(capsys):
    try:
        main(["design", "--plant", "nosuchplant", "--json"])
    except SystemExit as exc:  # argparse choices, or our own named error
        assert exc.code == 2
    else:
        assert "nosuchplant" in capsys.readouterr().err
