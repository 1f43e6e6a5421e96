"""A Fast DDS Discovery Server for one launch: the ``fast-discovery-server`` that the PyPI wheels ship.

With simple discovery every participant announces every endpoint to every other by multicast, so the
traffic grows with the square of the endpoints. With a Discovery Server each participant (a client) talks
to the server only, and the server tells each client about the endpoints it matches. ROS 2 turns a
participant into a client when ``ROS_DISCOVERY_SERVER`` is set (``ADDRESS:PORT``, the position in a
``;``-separated list being the server id); ``swarmnav launch --discovery server`` starts the server
(:class:`DiscoveryServer`), sets the variable for itself and its workers, and stops the server at the end.
Sensor hosts started by hand get it with ``swarmnav worker --discovery server --discovery-server ADDRESS:PORT``
(or the variable itself). Tools that should see the whole graph (``ros2 topic list``) need to be a *super
client*: ``ROS_SUPER_CLIENT=TRUE`` beside ``ROS_DISCOVERY_SERVER``.

The binary's run path does not point at the wheel's shared libraries, so it is started with
``LD_LIBRARY_PATH`` naming them (:func:`server_command`). Nothing here imports rclpy.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import subprocess
import sys
import sysconfig
import time
from pathlib import Path
from typing import Mapping

from msgs_json.parent import die_with_parent

__all__ = ["SERVER_ENV", "SUPER_CLIENT_ENV", "parse_server", "server_binary", "server_command", "DiscoveryServer",
           "DiscoveryServerError"]

#: What makes a ROS 2 participant (Fast DDS) a client of the servers it lists.
SERVER_ENV = "ROS_DISCOVERY_SERVER"
#: With it TRUE, a client sees every endpoint the server knows (for ros2 CLI tools and swarmnav inspect).
SUPER_CLIENT_ENV = "ROS_SUPER_CLIENT"
_READY = "Server is running"


class DiscoveryServerError(RuntimeError):
    """The discovery server could not be started (one line)."""


def parse_server(text: str) -> tuple[str, int]:
    """``"10.1.2.3:11811"`` -> ``("10.1.2.3", 11811)``; an IPv4 address and a port in 1..65535."""
    host, sep, port = str(text).rpartition(":")
    try:
        ipaddress.IPv4Address(host)
        number = int(port)
    except ValueError:
        number = -1
    if not sep or not 1 <= number <= 65535:
        raise ValueError(f"expected IPV4_ADDRESS:PORT, e.g. 127.0.0.1:11811, got {text!r}")
    return host, number


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port free on ``host`` now (the kernel's choice), so parallel launches do not share a server."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def server_binary() -> Path:
    """The wheels' ``fast-discovery-server`` beside this interpreter (``<prefix>/bin``), else on ``$PATH``."""
    here = Path(sys.prefix) / "bin" / "fast-discovery-server"
    if here.exists():
        return here
    import shutil

    found = shutil.which("fast-discovery-server")
    if found is None:
        raise DiscoveryServerError(f"fast-discovery-server: not found in {here.parent} nor on PATH "
                                   "(it comes with the ros_fastrtps wheel)")
    return Path(found)


def _library_path(base: str | None) -> str:
    """The wheel's library directories (``<prefix>/lib``, ``ros_fastrtps.libs``) before ``base``."""
    dirs = [str(Path(sys.prefix) / "lib"), str(Path(sysconfig.get_paths()["purelib"]) / "ros_fastrtps.libs")]
    return os.pathsep.join(dirs + ([base] if base else []))


def server_command(host: str, port: int, env: Mapping[str, str] | None = None) -> tuple[list[str], dict[str, str]]:
    """argv and environment of a server with id 0 listening on ``host:port`` (UDP)."""
    env = dict(os.environ if env is None else env)
    env["LD_LIBRARY_PATH"] = _library_path(env.get("LD_LIBRARY_PATH"))
    # The server is no ROS node: our participant profile (shared memory, heartbeats) is not for it.
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    env.pop(SERVER_ENV, None)
    return [str(server_binary()), "-i", "0", "-l", host, "-p", str(port)], env


class DiscoveryServer:
    """One ``fast-discovery-server`` subprocess: :meth:`start` waits until it says it runs; :meth:`stop` ends it.

    Parameters
    ----------
    address : str, optional
        ``ADDRESS:PORT`` to listen on; default 127.0.0.1 and a free port.
    """

    def __init__(self, address: str | None = None) -> None:
        if address is None:
            address = f"127.0.0.1:{free_udp_port()}"
        self.host, self.port = parse_server(address)
        self.proc: subprocess.Popen | None = None

    @property
    def address(self) -> str:
        """``ADDRESS:PORT``: the value of ``ROS_DISCOVERY_SERVER`` for its clients."""
        return f"{self.host}:{self.port}"

    def start(self, timeout: float = 10.0) -> DiscoveryServer:
        argv, env = server_command(self.host, self.port)
        # Own session: a Ctrl-C at the terminal reaches the launcher only, which then stops the server.
        self.proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, start_new_session=True,
                                     preexec_fn=die_with_parent)
        end = time.monotonic() + timeout
        seen: list[str] = []
        while time.monotonic() < end:
            line = self.proc.stdout.readline()
            if not line:  # exited
                break
            seen.append(line.strip())
            if _READY in line:
                import threading

                # Drained, so that a chatty server never blocks on a full pipe.
                threading.Thread(target=self.proc.stdout.read, daemon=True).start()
                return self
        self.stop()
        last = next((x for x in reversed(seen) if x), "no output")
        raise DiscoveryServerError(f"fast-discovery-server on {self.address} did not start: {last}")

    def stop(self) -> None:
        proc, self.proc = self.proc, None
        if proc is None or proc.poll() is not None:
            return
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

    def __enter__(self) -> DiscoveryServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
