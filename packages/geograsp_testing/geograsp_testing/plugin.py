"""pytest plugin (entry point ``pytest11``): fixtures for integration tests over topics.

- ``domain``: a free ROS domain id, leased for the test (so that parallel tests never hear each
  other);
- ``probe``: a :class:`~geograsp_testing.testing.TopicProbe` node on that domain;
- ``graph``: a :class:`~geograsp_testing.testing.NodeGraph`; ``graph.start(name, **params)`` starts
  a node. At teardown every node is stopped, and the test fails if one is left running or exited
  non-zero. A failing test's report ends with the last lines its nodes logged (section "node
  logs").
"""

from __future__ import annotations

import pytest

from .testing import IsolatedDomain, NodeGraph, TopicProbe

NODE_LOG_LINES = 200  # the newest lines of the nodes' logs a failing test's report shows
_GRAPH = pytest.StashKey[NodeGraph]()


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
def graph(domain, request):
    """Start nodes with graph.start(name, **params).

    Teardown stops them and checks they all exit 0.
    """
    g = NodeGraph(domain)
    request.node.stash[_GRAPH] = g
    yield g
    codes = g.stop()
    assert not g.alive(), f"processes left running: {g.alive()}"
    bad = {n: c for n, c in codes.items() if c != 0}
    assert not bad, f"nodes exited non-zero: {bad}\n" + "\n".join(g.output[-30:])


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """Add what a failing graph test's nodes logged to its report."""
    report = yield
    g = item.stash.get(_GRAPH, None)
    if g is not None and report.failed and g.output:
        report.sections.append(("node logs", "\n".join(g.output[-NODE_LOG_LINES:])))
    return report
