"""Who a run's nodes discover: this machine only, or this machine and the peers it names.

ROS 2 Jazzy discovers peers on the whole subnet by default, and a ROS_DOMAIN_ID leased on one
machine says nothing about another: two lab machines may pick the same domain, and then a
stranger's ``/sarcos/joint_command`` or ``/estop`` would reach our arm. A run therefore keeps
discovery to this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``); a run split over hosts
names its peers, which are then contacted directly (``ROS_STATIC_PEERS``) and nobody else is.
Processes on this machine (``ros2 topic echo``, a test's node) are discovered either way.

Without multicast, a process that starts after another is often first seen at that one's next
periodic announcement, every 3 s by Fast DDS's default; the runner and its nodes therefore load
the Fast DDS profile ``fastdds_profile.xml`` (announcements every 0.25 s, heartbeats every 0.1 s:
see the file), unless the user names a profile of their own in ``FASTRTPS_DEFAULT_PROFILES_FILE``.
"""

from __future__ import annotations

import ipaddress
import os
import socket
from pathlib import Path

DISCOVERY_RANGE_ENV = "ROS_AUTOMATIC_DISCOVERY_RANGE"
STATIC_PEERS_ENV = "ROS_STATIC_PEERS"
PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
FASTDDS_PROFILE = Path(__file__).with_name("fastdds_profile.xml")
MAX_PEERS = 32  # rmw's limit on static peers


class PeerError(ValueError):
    """A named peer is not an address and does not resolve to one."""


def resolve_peers(text: str) -> tuple[str, ...]:
    """Return the addresses of a comma-separated list of peer hosts (IP addresses or host names).

    A host name is resolved here, so that a name that does not resolve is refused before anything
    starts. Duplicates are dropped, the order is kept.
    """
    names = [item.strip() for item in text.split(",") if item.strip()]
    if not names:
        raise PeerError("no peer named: give host addresses or names, separated by commas")
    addresses: list[str] = []
    for name in names:
        try:
            address = str(ipaddress.ip_address(name))
        except ValueError:
            try:
                infos = socket.getaddrinfo(name, None, type=socket.SOCK_DGRAM)
            except (socket.gaierror, UnicodeError) as exc:
                raise PeerError(f"peer {name!r} is not an address and does not resolve ({exc})")
            address = str(infos[0][4][0])
        if address not in addresses:
            addresses.append(address)
    if len(addresses) > MAX_PEERS:
        raise PeerError(f"{len(addresses)} peers named; ROS 2 takes at most {MAX_PEERS}")
    return tuple(addresses)


def discovery_environment(peers: tuple[str, ...] = ()) -> dict[str, str]:
    """Return the environment that keeps discovery to this machine and the named ``peers``.

    ``peers`` are addresses (:func:`resolve_peers`). With no peers, ``ROS_STATIC_PEERS`` is set
    empty, so that a value inherited from the user's shell does not widen a one-host run. It
    names the Fast DDS profile too (:func:`middleware_environment`).
    """
    return {
        DISCOVERY_RANGE_ENV: "LOCALHOST",
        STATIC_PEERS_ENV: ";".join(peers),
        **middleware_environment(),
    }


def middleware_environment() -> dict[str, str]:
    """Return the environment that loads :data:`FASTDDS_PROFILE`, or the user's own profile."""
    return {PROFILES_ENV: os.environ.get(PROFILES_ENV) or str(FASTDDS_PROFILE)}
