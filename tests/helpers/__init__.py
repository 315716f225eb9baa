"""What several test folders (and some benchmarks) share, one copy each.

* ``cli``: ``pendhil`` in a subprocess (the command, its environment, its answer);
* ``ports``: a free TCP port on the loopback interface;
* ``remote_bus``: a python-can-remote bus server on 127.0.0.1 and profiles that use it;
* ``scenarios``: the HIL test scenario and the default scenario made long;
* ``crash``: the SIGKILL-and-recover harness of a recording session;
* ``nonlinear_reference``: the numpy reference model of the nonlinear plant.

tests/conftest.py puts tests/ on ``sys.path`` (``import helpers`` from every folder) and
wraps these in fixtures; benchmarks insert tests/ themselves. Nothing here imports an
optional package at module level: a fixture that needs one skips with its name.
"""
