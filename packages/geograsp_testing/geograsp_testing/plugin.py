"""pytest plugin (entry point ``pytest11``): fixtures for integration tests over topics.

- ``domain``: a free ROS domain id, leased for the test (so that parallel tests never hear each other);
- ``probe``: a :class:`~geograsp_testing.testing.TopicProbe` node on that domain;
- ``graph``: a :class:`~geograsp_testing.testing.NodeGraph`; ``graph.start(name, **params)`` starts a node.
  At teardown every node is stopped, and the test fails if one is left running or exited non-zero.
"""
from __future__ import annotations

import pytest

from .testing import IsolatedDomain, NodeGraph, TopicProbe


@pytest.fixture
def domain():
    lease = IsolatedDomain()
    yield lease.domain_id
    lease.release()


@pytest.fixture
def probe(domain):
    p = TopicProbe(domain)
    yield p
    p.close()


@pytest.fixture
def graph(domain):
    """Start nodes with graph.start(name, **params). Teardown stops them and checks they all exit 0."""
    g = NodeGraph(domain)
    yield g
    codes = g.stop()
    assert not g.alive(), f"processes left running: {g.alive()}"
    bad = {n: c for n, c in codes.items() if c != 0}
    assert not bad, f"nodes exited non-zero: {bad}\n" + "\n".join(g.output[-30:])
