"""Leases on ROS domain ids, so that launches, benchmarks and tests running at once never share a domain.

A domain picked for a launch (neither ``--domain-id`` nor ``$ROS_DOMAIN_ID``) used to be a hash of the seed
and the pid into 100-199: two launches at once, e.g. a sweep of launches in parallel, then met in one
domain with a probability that grows with every launch (ten at once: about one chance in three). Without
authentication they would hear each other's sensors. :func:`lease_domain` takes the first id from the hashed
one on that is not leased by another process of this machine: an exclusive ``flock`` on
``<directory>/<id>.lock``, held for as long as the lease (the kernel drops it when the process dies, so a
crashed launch leaves nothing leased). A domain given by the user is theirs and is not leased.

Nothing here imports rclpy.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

__all__ = ["DomainLease", "NoFreeDomain", "lease_domain", "lease_directory", "PICKED_RANGE"]

#: The ids a picked domain comes from: away from the default domain 0 and below 232 (Fast DDS's port range).
PICKED_RANGE = range(100, 200)

#: Overrides where the lock files live (default: the system's temporary directory).
DIRECTORY_ENV = "SWARMNAV_DOMAIN_LOCKS"


class NoFreeDomain(RuntimeError):
    """Every id of the range is leased by another process."""


class DomainLease:
    """One leased domain id: ``id``; :meth:`release` (or leaving a ``with`` block) frees it."""

    def __init__(self, domain_id: int, fd: int, path: Path) -> None:
        self.id = domain_id
        self.path = path
        self._fd: int | None = fd

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        """Free the id (idempotent); the lock file stays, for the next lease to reuse."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __repr__(self) -> str:
        return f"DomainLease({self.id}, {'held' if self.held else 'released'})"


def lease_directory() -> Path:
    """Where the lock files are: ``$SWARMNAV_DOMAIN_LOCKS``, else ``<tmp>/swarmnav-domains``."""
    return Path(os.environ.get(DIRECTORY_ENV) or Path(tempfile.gettempdir()) / "swarmnav-domains")


def _open_shared_directory(directory: Path) -> None:
    # Sticky and world-writable like /tmp itself: every user's launches lease from one set of ids.
    try:
        directory.mkdir(mode=0o1777, parents=True)
        os.chmod(directory, 0o1777)
    except FileExistsError:
        pass


def _try_lock(path: Path) -> int | None:
    """A descriptor of ``path`` holding its exclusive lock, or None if another process holds it."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CREAT, 0o666)  # flock needs no write access
    except PermissionError:  # a lock file we may not even read: not ours to take
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def lease_domain(start: int, *, ids: range = PICKED_RANGE, directory: Path | str | None = None) -> DomainLease:
    """Lease the first free domain id of ``ids``, trying ``start`` first and going up (wrapping round).

    Parameters
    ----------
    start : int
        The preferred id (reduced into ``ids``), e.g. :func:`swarmnav.launch.launcher.pick_domain_id`'s.
    ids : range
        The ids to lease from.
    directory : path, optional
        Where the lock files are (default :func:`lease_directory`); processes that should never share a
        domain must use the same one.

    Raises
    ------
    NoFreeDomain
        Every id of ``ids`` is leased.
    """
    if not isinstance(ids, range) or len(ids) == 0 or ids.step != 1:
        raise ValueError(f"ids: expected a non-empty range of step 1, got {ids!r}")
    if ids.start < 0 or ids.stop > 233:
        raise ValueError(f"ids: domain ids must be in [0, 232], got {ids!r}")
    where = Path(directory) if directory is not None else lease_directory()
    _open_shared_directory(where)
    first = (int(start) - ids.start) % len(ids)
    for k in range(len(ids)):
        domain = ids[(first + k) % len(ids)]
        path = where / f"{domain}.lock"
        fd = _try_lock(path)
        if fd is not None:
            return DomainLease(domain, fd, path)
    raise NoFreeDomain(f"no free ROS domain in {ids.start}-{ids.stop - 1}: every one is leased ({where}); "
                       "give one with --domain-id")
