"""pytest plugin (entry point ``pytest11``): fixtures for integration tests over topics.

- ``domain``: a free ROS domain id, leased for the test (so that parallel tests never hear each
  other);
- ``probe``: a :class:`~geograsp_testing.testing.TopicProbe` node on that domain;
- ``graph``: a :class:`~geograsp_testing.testing.NodeGraph`; ``graph.start(name, **params)`` starts
  a node. At teardown every node is stopped, and the test fails if one is left running or exited
  non-zero. A failing test's report ends with the last lines its nodes logged (section "node
  logs");
- ``scenario``: a shipped scenario's file by its name, ``scenario("box_conveyor")`` (a str, as a
  node's ``scenario_file`` takes it); ``scenario_file``: the default one, ``parabola``.
"""

from __future__ import annotations

import pytest

from geograsp_core.config_paths import config_dir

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


@pytest.fixture
def scenario():
    """Return a function: a shipped scenario's name -> its file (config/scenarios/NAME.yaml)."""
    folder = config_dir() / "scenarios"

    def path(name: str) -> str:
        file = folder / f"{name}.yaml"
        if not file.is_file():
            shipped = ", ".join(sorted(p.stem for p in folder.glob("*.yaml")))
            raise FileNotFoundError(f"no shipped scenario {name!r}; there are: {shipped}")
        return str(file)

    return path


@pytest.fixture
def scenario_file(scenario):
    """Return the default scenario's file (``parabola``: a ball thrown into the upturned hand)."""
    return scenario("parabola")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """Add what a failing graph test's nodes logged to its report."""
    report = yield
    g = item.stash.get(_GRAPH, None)
    if g is not None and report.failed and g.output:
        report.sections.append(("node logs", "\n".join(g.output[-NODE_LOG_LINES:])))
    return report
