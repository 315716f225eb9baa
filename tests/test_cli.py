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


# ---- conventions: version, quiet, completion, actions -------------------------------------
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from importlib import resources  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from helpers.cli import cli_cmd, cli_env, run_cli  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def test_version_names_the_git_revision():
    rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                         text=True)
    r = run_cli("--version")
    assert r.returncode == 0 and r.stdout.startswith("pendhil ")
    if rev.returncode == 0:  # a checkout: the revision is in it
        assert f"(git {rev.stdout.strip()[:12]}" in r.stdout


def test_log_alone_lists_like_fmu_alone_shows_its_path(tmp_path, capsys):
    (tmp_path / "logs").mkdir()
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["log"]) == 0
        assert "no sessions in logs" in capsys.readouterr().out
    finally:
        os.chdir(cwd)


def test_no_progress_bar_off_a_terminal_and_none_with_quiet(tmp_path):
    text = (resources.files("pendhil.scenario") / "scenarios" / "default.toml").read_text()
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 8.0", "duration = 0.3", 1).replace(
        "t = 4.0", "t = 0.1", 1))
    for extra in ((), ("--quiet",)):
        r = run_cli(*extra, "sim", "--scenario", str(short), "--no-log", "--no-plot")
        assert r.returncode == 0, r.stderr
        assert "step/s" not in r.stderr and "\r" not in r.stderr, r.stderr  # no tqdm bar


def test_a_progress_bar_on_a_terminal(tmp_path):
    """On a terminal stderr the run shows tqdm's bar (off one it imports no tqdm at all:
    tests/test_designcache.py)."""
    import fcntl
    import pty
    import struct
    import termios

    text = (resources.files("pendhil.scenario") / "scenarios" / "default.toml").read_text()
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 8.0", "duration = 0.3", 1).replace(
        "t = 4.0", "t = 0.1", 1))
    leader, follower = pty.openpty()
    # 24 rows, 100 columns: a terminal of no width gets an empty bar
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    try:
        r = subprocess.run(cli_cmd("sim", "--scenario", str(short), "--no-log", "--no-plot"),
                           stdout=subprocess.PIPE, stderr=follower, env=cli_env(),
                           timeout=300, check=False)
        os.close(follower)
        follower = -1
        seen = b""
        while True:
            try:
                chunk = os.read(leader, 65536)
            except OSError:  # the terminal closed
                break
            if not chunk:
                break
            seen += chunk
    finally:
        os.close(leader)
        if follower >= 0:
            os.close(follower)
    assert r.returncode == 0
    assert b"default:   0%|" in seen and b"/300 [" in seen and b"step/s]" in seen, seen


def test_shell_completion_completes_commands_and_options(tmp_path):
    pytest.importorskip("argcomplete")
    out = tmp_path / "completions"
    for line, want in (("pendhil lo", "log"), ("pendhil log ex", "export"),
                       ("pendhil hil --prof", "--profile")):
        env = {"_ARGCOMPLETE": "1", "_ARGCOMPLETE_IFS": "\n", "COMP_LINE": line,
               "COMP_POINT": str(len(line)), "_ARGCOMPLETE_STDOUT_FILENAME": str(out)}
        r = run_cli(env=env)
        assert r.returncode == 0, r.stderr
        got = [w.strip() for w in out.read_text().split("\n")]
        assert want in got, (line, got)


@pytest.mark.parametrize("user", [None, "2"])
def test_a_command_runs_blas_on_one_thread_unless_the_user_chose(user):
    """``pendhil`` sets OPENBLAS_NUM_THREADS=1 before numpy starts (its threads cost every
    command ~0.1 s of CPU for matrices OpenBLAS never splits); a value the user set stays,
    and a program that imported numpy first keeps its threads."""
    code = ("import os, sys\n"
            "from pendhil.cli import main\n"
            "main(['sim', '--list'])\n"
            "import numpy as np\n"
            "np.linalg.solve(np.eye(3), np.ones(3))\n"
            "print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')))\n")
    env = cli_env()
    env.pop("OPENBLAS_NUM_THREADS", None)
    if user is not None:
        env["OPENBLAS_NUM_THREADS"] = user
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    value, threads = r.stdout.split()[-2:]
    assert value == (user or "1")
    if user is None and os.path.isdir("/proc/self/task"):
        assert threads == "1"  # no BLAS threads beside the main one
    first = subprocess.run([sys.executable, "-c", "import numpy, os\n"
                            "from pendhil.cli import _single_threaded_blas\n"
                            "_single_threaded_blas()\n"
                            "print(os.environ.get('OPENBLAS_NUM_THREADS'))"],
                           capture_output=True, text=True, env=env, timeout=120)
    assert first.stdout.strip() == (user or "None")


def test_the_program_freezes_the_collector_at_its_end_and_main_does_not():
    """``pendhil`` (the console script and ``python -m pendhil``: ``cli.entry``) freezes
    the garbage collector once the command is done, so the interpreter's teardown skips
    collecting what the command made; ``main()``, which tests and programs call, leaves
    the collector alone. The program's output is complete either way."""
    import gc

    before = gc.get_freeze_count()
    assert main(["sim", "--list"]) == 0
    assert gc.get_freeze_count() == before
    code = ("import gc, sys\n"
            "from pendhil.cli import entry\n"
            "sys.argv = ['pendhil', 'sim', '--list', '--json']\n"
            "rc = entry()\n"
            "print(rc, gc.get_freeze_count() > 0)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=cli_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    *doc, last = r.stdout.strip().splitlines()
    assert last == "0 True"
    assert "default" in json.loads("\n".join(doc))["scenarios"]
