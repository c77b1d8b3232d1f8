"""Fixtures of the integration tests over topics: an isolated ROS domain, a probe node, node processes."""
from __future__ import annotations

from pathlib import Path

import pytest

from geograsp_controller.testing import IsolatedDomain, NodeGraph, TopicProbe

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "config" / "scenarios"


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


@pytest.fixture
def scenario_dir():
    return SCENARIOS


@pytest.fixture
def scenario_file():
    return str(SCENARIOS / "parabola.yaml")
