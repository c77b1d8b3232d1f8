"""Fixtures of the integration tests over topics.

``domain``, ``probe`` and ``graph`` come from the geograsp_testing pytest plugin; these add the
repository's scenarios.
"""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "config" / "scenarios"


@pytest.fixture
def scenario_dir():
    return SCENARIOS


@pytest.fixture
def scenario_file():
    return str(SCENARIOS / "parabola.yaml")
