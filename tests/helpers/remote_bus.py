"""A python-can-remote bus server on 127.0.0.1 (the ``remote`` profile's cross-process bus,
drivers/profiles/remote.toml) and the profile files that point at it.

The server is the real one (``python -m can_remote``) on a python-can virtual bus of a
private channel name, at a free port; it is ended when the context closes.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from .ports import free_port


@dataclass(frozen=True)
class RemoteServer:
    """A running server: its port on 127.0.0.1."""

    port: int

    @property
    def channel(self) -> str:
        """The python-can channel of the server (``ws://127.0.0.1:PORT/``)."""
        return f"ws://127.0.0.1:{self.port}/"

    def profile(self, path: Path, *, name: str, rig: str,
                key_file: Path | None = None) -> Path:
        """Write a bus profile of this server to ``path``: 1 Mbit/s, own frames not
        received, the rig ``rig`` ("virtual": in the controller's process, "external":
        ``pendhil rig``), the valve-command key ``key_file`` (none: the profile has no
        key line)."""
        key = f'key_file = "{key_file}"\n' if key_file is not None else ""
        path.write_text(f'name = "{name}"\ninterface = "remote"\n'
                        f'channel = "{self.channel}"\nbitrate = 1000000\n'
                        f'rig = "{rig}"\n{key}'
                        '[options]\nreceive_own_messages = false\n')
        return path


@contextmanager
def remote_server(log: Path | None = None, timeout: float = 60.0) -> Iterator[RemoteServer]:
    """Start a server, wait (up to ``timeout`` s) until it accepts a connection, yield it,
    end it. Its output goes to ``log`` (none: discarded); a server that exits or never
    listens raises RuntimeError (with the log's text)."""
    port = free_port()
    out = log.open("w") if log is not None else subprocess.DEVNULL
    server = subprocess.Popen([sys.executable, "-m", "can_remote", "--interface", "virtual",
                               "--channel", f"test-{uuid.uuid4().hex[:8]}",
                               "--host", "127.0.0.1", "--port", str(port)],
                              stdout=out, stderr=subprocess.STDOUT)

    def said() -> str:
        return log.read_text() if log is not None else ""

    try:
        deadline = time.monotonic() + timeout
        while True:
            if server.poll() is not None:
                raise RuntimeError(f"the python-can-remote server exited "
                                   f"{server.returncode}: {said()}")
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"the python-can-remote server never listened: "
                                       f"{said()}") from None
                time.sleep(0.1)
        yield RemoteServer(port)
    finally:
        server.terminate()
        server.wait(timeout=30)
        if log is not None:
            out.close()  # type: ignore[union-attr]
