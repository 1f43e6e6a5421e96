"""Several hosts on one machine: Linux network namespaces joined by a bridge, for a swarm across "machines".

:class:`NetnsHosts` makes, for one run, a switch namespace holding a bridge and one namespace per host, each
joined to the bridge by a veth pair, with a private address of a /24 picked at random for the run
(10.x.y.0/24; every name carries the run's tag, so parallel runs do not meet). A host's commands run with
``ip netns exec`` in its network namespace and under ``unshare --ipc --mount --uts`` with a fresh tmpfs on
``/dev/shm`` and a hostname of its own: POSIX shared memory (Fast DDS's SHM transport) lives in ``/dev/shm``,
a file system that an IPC namespace alone does not separate, so only this makes shared memory unable to
bridge the hosts and DDS must use UDP. Each host routes multicast (224.0.0.0/4, DDS's simple discovery) on
its link; the bridge floods it (snooping off). Nothing is added to the machine's own namespace: traffic
stays on the namespaces' own addresses. Everything is removed on :meth:`NetnsHosts.close` (``with``, and at
exit), whatever happened.

``python -m swarmnav.tools.netns_demo`` runs a mission on three such hosts (the launch on one, ``swarmnav worker``
on the two others) and compares it with ``swarmnav run``; ``--link-down`` takes one sensor host off the
network mid-mission and brings it back. Needs root (``CAP_SYS_ADMIN``, ``CAP_NET_ADMIN``).
"""

from __future__ import annotations

import atexit
import os
import secrets
import signal
import subprocess
from dataclasses import dataclass
from typing import Sequence

__all__ = ["NetnsHosts", "Host", "namespaces_unavailable"]

#: Run inside a host: its own /dev/shm and hostname, then the command.
_ENTER = 'mount -t tmpfs swarmnav-shm /dev/shm && hostname "$0" && exec "$@"'


def _ip(*args: str) -> None:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True)
    if proc.returncode:
        raise OSError(f"ip {' '.join(args)}: {proc.stderr.strip() or f'exit status {proc.returncode}'}")


def namespaces_unavailable() -> str | None:
    """Why network namespaces cannot be made here (not root, no ``ip``/``unshare``), or None if they can."""
    import shutil

    if os.geteuid() != 0:
        return "network namespaces need root (CAP_SYS_ADMIN and CAP_NET_ADMIN)"
    for tool in ("ip", "unshare", "mount"):
        if shutil.which(tool) is None:
            return f"{tool}: not found"
    probe = f"swnprobe{secrets.token_hex(3)}"
    try:
        _ip("netns", "add", probe)
    except OSError as exc:
        return f"cannot make a network namespace: {exc}"
    try:
        enter = subprocess.run(["ip", "netns", "exec", probe, "unshare", "--ipc", "--mount", "--uts", "sh", "-c",
                                _ENTER, "probe", "true"], capture_output=True, text=True)
    finally:
        _ip("netns", "del", probe)
    if enter.returncode:
        return f"cannot enter a host namespace: {enter.stderr.strip() or enter.returncode}"
    return None


@dataclass(frozen=True)
class Host:
    """One host: its name, network namespace, interface and address."""

    name: str
    netns: str
    address: str

    def prefix(self) -> list[str]:
        """argv that runs what follows on this host (network, IPC, mount and UTS namespaces of its own)."""
        return ["ip", "netns", "exec", self.netns, "unshare", "--ipc", "--mount", "--uts", "sh", "-c", _ENTER,
                self.name]


class NetnsHosts:
    """Hosts ``names`` as network namespaces on one bridge, made by :meth:`open`, removed by :meth:`close`.

    Parameters
    ----------
    names : sequence of str
        Host names (letters and digits, at most 8 characters each).
    """

    def __init__(self, names: Sequence[str] = ("world", "hosta", "hostb")) -> None:
        names = list(names)
        if not names or len(set(names)) != len(names) or not all(n.isalnum() and len(n) <= 8 for n in names):
            raise ValueError(f"names: expected distinct alphanumeric names of at most 8 characters, got {names!r}")
        self.tag = secrets.token_hex(3)
        a, b = 16 + secrets.randbelow(224), secrets.randbelow(256)
        self.subnet = f"10.{a}.{b}.0/24"
        self.switch = f"swn{self.tag}sw"
        self.hosts = {n: Host(n, f"swn{self.tag}{n}", f"10.{a}.{b}.{k + 1}") for k, n in enumerate(names)}
        self._made: list[str] = []
        self._procs: list[subprocess.Popen] = []

    def open(self) -> NetnsHosts:
        atexit.register(self.close)
        try:
            _ip("netns", "add", self.switch)
            self._made.append(self.switch)
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0")
            _ip("-n", self.switch, "link", "set", "br0", "up")
            for k, host in enumerate(self.hosts.values()):
                _ip("netns", "add", host.netns)
                self._made.append(host.netns)
                _ip("-n", self.switch, "link", "add", f"v{k}", "type", "veth", "peer", "name", "eth0", "netns",
                    host.netns)
                _ip("-n", self.switch, "link", "set", f"v{k}", "master", "br0", "up")
                _ip("-n", host.netns, "addr", "add", f"{host.address}/24", "dev", "eth0")
                _ip("-n", host.netns, "link", "set", "lo", "up")
                self.link(host.name, up=True)
        except BaseException:
            self.close()
            raise
        return self

    def link(self, name: str, *, up: bool) -> None:
        """Bring host ``name``'s link up (with its multicast route, which a link going down loses) or down."""
        ns = self.hosts[name].netns
        _ip("-n", ns, "link", "set", "eth0", "up" if up else "down")
        if up:
            _ip("-n", ns, "route", "replace", "224.0.0.0/4", "dev", "eth0")

    def traffic(self, name: str) -> dict[str, int]:
        """Bytes and packets host ``name``'s link carried so far (``rx_bytes``, ``tx_bytes``, ...)."""
        import json

        proc = subprocess.run(["ip", "-n", self.hosts[name].netns, "-s", "-j", "link", "show", "eth0"],
                              capture_output=True, text=True, check=True)
        stats = json.loads(proc.stdout)[0]["stats64"]
        return {f"{d}_{k}": int(stats[d][k]) for d in ("rx", "tx") for k in ("bytes", "packets")}

    def start(self, name: str, argv: Sequence[str], *, env: dict[str, str] | None = None,
              **popen: object) -> subprocess.Popen:
        """Start ``argv`` on host ``name``; it is killed by :meth:`close` if still running."""
        proc = subprocess.Popen([*self.hosts[name].prefix(), *argv], env=env, start_new_session=True,
                                **popen)  # type: ignore[arg-type]
        self._procs.append(proc)
        return proc

    def close(self) -> None:
        """Kill what was started, delete every namespace made (their links and the bridge go with them)."""
        for proc in self._procs:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()
        self._procs = []
        for ns in reversed(self._made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        self._made = []

    def __enter__(self) -> NetnsHosts:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()
