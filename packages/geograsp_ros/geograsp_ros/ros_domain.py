"""Pick a ROS_DOMAIN_ID no other geograsp run on this machine is using.

So runs never hear each other.

A domain is taken by holding an exclusive ``flock`` on ``$TMPDIR/geograsp-domains/<id>.lock`` for
the lifetime of the returned :class:`DomainLease`; the lock disappears with the process, even on
SIGKILL. IDs 1-101 are used (0 is everyone's default; 101 is the highest ID whose DDS ports are
valid on Linux for many participants per domain).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

FIRST_DOMAIN = 1
LAST_DOMAIN = 101


class NoFreeDomain(RuntimeError):
    """Every domain in the range is held by another geograsp run."""


class DomainLease:
    def __init__(self, domain_id: int, handle) -> None:
        self.domain_id = domain_id
        self._handle = handle

    def release(self) -> None:
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _lock_dir() -> Path:
    path = Path(tempfile.gettempdir()) / "geograsp-domains"
    path.mkdir(exist_ok=True)
    return path


def try_lease(domain_id: int) -> DomainLease | None:
    """Lease ``domain_id`` if no other geograsp process holds it."""
    handle = open(_lock_dir() / f"{domain_id}.lock", "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    return DomainLease(domain_id, handle)


def lease_free_domain(start: int | None = None) -> DomainLease:
    """Lease the first free domain, scanning from ``start``.

    Default: derived from the pid, to spread runs.
    """
    span = LAST_DOMAIN - FIRST_DOMAIN + 1
    first = (os.getpid() % span) if start is None else (start - FIRST_DOMAIN) % span
    for k in range(span):
        lease = try_lease(FIRST_DOMAIN + (first + k) % span)
        if lease is not None:
            return lease
    raise NoFreeDomain(
        f"all ROS domains {FIRST_DOMAIN}-{LAST_DOMAIN} are in use by other geograsp runs"
    )
