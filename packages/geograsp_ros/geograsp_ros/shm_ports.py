"""Half-made Fast DDS shared-memory ports: find them and remove them before a process starts DDS.

Fast DDS gives every listening locator of a participant a shared-memory port as well: a segment
``/dev/shm/fastrtps_port<N>``, where N is the locator's UDP port number. Those numbers repeat from
run to run on a machine (they follow the domain and the participant's index in it), so the same
segment names are opened again and again by different processes.

A port segment is a Boost.Interprocess managed segment. Its creator sizes the file, then builds the
segment and marks it built in its first 32-bit word (0 uninitialised, 1 initialising, 2 built, 3
corrupted). A process killed between the two, for example by a SIGKILL during its start-up, leaves
a file whose mark stays 0 forever, and every later process that opens that port waits for the mark
without end: its participant's creation never returns, so its node never comes up and its run's
graph never connects. One such file stalled every run whose domain led a node to that port number
(gdb: the node's main thread in ``SharedMemGlobal::open_port_internal``, spinning in Boost's
``priv_open_or_create``).

Fast DDS recovers from a port whose owner died after building it (its health check on opening
it), and ``fastdds shm clean`` removes ports whose lock file nobody holds; neither touches a port
that was never built, since such a port has no lock file yet. :func:`remove_unbuilt_ports` removes
a port segment only when it is unbuilt (mark 0 or 1), older than :data:`MIN_AGE_S`, and open or
mapped by no process on this machine: its creator is gone, so nobody can ever build it, and the
next process to open the port creates it anew. Pure standard library: no rclpy, no DDS.
"""

from __future__ import annotations

import os
import re
import struct
import time
from collections.abc import Callable
from pathlib import Path

SHM_DIR = Path("/dev/shm")
PORT_SEGMENT = re.compile(r"fastrtps_port\d+")  # the port's segment (not its _el/_sl lock files)
UNBUILT_STATES = (0, 1)  # the state word of a segment sized but not (yet) built
MIN_AGE_S = 10.0  # a live creator builds its segment within microseconds of sizing it


def segment_state(path: Path) -> int | None:
    """Return the Boost.Interprocess state word of segment ``path``, or None if it has none.

    None: the file is gone, unreadable or shorter than the word (still being sized).
    """
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        head = os.read(fd, 4)
    except OSError:
        return None
    finally:
        os.close(fd)
    return struct.unpack("<I", head)[0] if len(head) == 4 else None


def held_paths(candidates: set[str]) -> set[str]:
    """Return those of ``candidates`` (absolute paths) that some process has open or mapped."""
    held: set[str] = set()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        fd_dir = f"/proc/{pid}/fd"
        try:
            for fd in os.listdir(fd_dir):
                target = _readlink(f"{fd_dir}/{fd}")
                if target in candidates:
                    held.add(target)
            with open(f"/proc/{pid}/maps") as maps:
                for line in maps:
                    path = line.rstrip("\n").partition("/")[2]
                    if path and "/" + path in candidates:
                        held.add("/" + path)
        except OSError:  # the process ended, or is another user's: its holds are not visible
            continue
    return held


def _readlink(path: str) -> str | None:
    try:
        return os.readlink(path)
    except OSError:
        return None


def unbuilt_ports(
    shm_dir: Path = SHM_DIR, min_age_s: float = MIN_AGE_S, now: float | None = None
) -> list[Path]:
    """Return the port segments in ``shm_dir`` that nobody can ever build (see the module doc).

    Unbuilt (state 0 or 1), last changed at least ``min_age_s`` before ``now`` (wall-clock s,
    default: now), and open or mapped by no process.
    """
    now = time.time() if now is None else now
    try:
        entries = [e for e in os.scandir(shm_dir) if PORT_SEGMENT.fullmatch(e.name)]
    except OSError:  # no shared-memory folder: nothing of Fast DDS's to look at
        return []
    candidates: dict[str, Path] = {}
    for entry in entries:
        try:
            changed = entry.stat().st_mtime  # set when the creator sized the file
        except OSError:
            continue
        path = shm_dir / entry.name
        if now - changed >= min_age_s and segment_state(path) in UNBUILT_STATES:
            candidates[str(path.resolve())] = path
    if not candidates:
        return []
    held = held_paths(set(candidates))
    return sorted(path for key, path in candidates.items() if key not in held)


def remove_unbuilt_ports(
    shm_dir: Path = SHM_DIR, min_age_s: float = MIN_AGE_S, now: float | None = None
) -> list[Path]:
    """Remove the segments :func:`unbuilt_ports` finds; returns the ones this call removed.

    A segment another process removed first, or one this user may not remove, is skipped.
    """
    removed = []
    for path in unbuilt_ports(shm_dir, min_age_s, now):
        try:
            path.unlink()
        except OSError:
            continue
        removed.append(path)
    return removed


def clear_unbuilt_ports(say: Callable[[str], None], shm_dir: Path = SHM_DIR) -> list[Path]:
    """Remove the unbuilt port segments, and say so in one line if there were any.

    Called by every geograsp process before it creates its DDS participant (``rclpy.init``).
    """
    removed = remove_unbuilt_ports(shm_dir)
    if removed:
        names = ", ".join(path.name for path in removed)
        say(
            f"removed {len(removed)} Fast DDS shared-memory port(s) that a killed process left "
            f"half-made in {shm_dir} ({names}): a process opening one waits forever, so its "
            "node would never come up"
        )
    return removed
